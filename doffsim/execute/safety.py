"""Safety of a plan near a person: clearance, contact force per body region, tool speed.

The robot works at a person's face. While a plan is executed in the full
simulation, :class:`SafetyMonitor` records, per body region of ISO/TS
15066:2016 (Table A.2), the smallest robot-to-person clearance and the
largest contact force between the robot (or the PPE it holds) and the
person, and the robot's tool speed near the head. A region whose peak force
exceeds its quasi-static limit makes the plan unsafe. Transient contact may
reach twice the limit except on the head, but a 2 ms simulation cannot tell
transient from quasi-static reliably, so doffsim applies the quasi-static
limits to every contact (the conservative reading).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from doffsim.ik.broadphase import SpherePairs
from doffsim.scene.handle import SceneHandle
from doffsim.scene.names import BIN_PREFIX, HUMAN_PREFIX, PPE_PREFIX
from doffsim.validation import FrozenMap

#: ISO/TS 15066:2016 Table A.2, maximum permissible quasi-static contact force
#: per body region [N] (STACK_NOTES.md).
ISO_TS_15066_LIMITS = FrozenMap({
    "skull_forehead": 130.0,
    "face": 65.0,
    "neck": 150.0,
    "back_shoulders": 210.0,
    "chest": 140.0,
    "abdomen": 110.0,
    "pelvis": 180.0,
    "upper_arm_elbow": 150.0,
    "lower_arm_wrist": 160.0,
    "hand_fingers": 140.0,
    "thigh_knee": 220.0,
    "lower_leg": 130.0,
})
REGIONS = tuple(ISO_TS_15066_LIMITS)
HEAD_REGIONS = ("skull_forehead", "face")
#: The tool counts as near the head within this distance [m].
NEAR_HEAD = 0.25
_SEARCH = 0.5  # [m] clearance search radius; farther reads as 0.5
_FIRST3 = np.arange(3)  # normal and two tangential force rows of a contact

_BODY_REGION = {
    "pelvis": "pelvis",
    "upper_arm": "upper_arm_elbow",
    "forearm": "lower_arm_wrist",
    "hand": "hand_fingers",
    "thigh": "thigh_knee",
    "shank": "lower_leg",
    "foot": "lower_leg",
}


@dataclass(frozen=True)
class SafetyReport:
    """Safety of one executed plan.

    Attributes:
        min_clearance: Region -> smallest robot-to-person distance [m]
            (negative: penetration; capped at the 0.5 m search radius).
        peak_force: Region -> largest contact force from the robot or held PPE [N].
        limits: Region -> ISO/TS 15066 quasi-static limit [N].
        max_tool_speed_near_head: Fastest tool speed within 0.25 m of the head [m/s].
        unsafe_regions: Regions whose peak force exceeds the limit.
    """

    min_clearance: FrozenMap
    peak_force: FrozenMap
    limits: FrozenMap
    max_tool_speed_near_head: float
    unsafe_regions: tuple[str, ...]

    @property
    def safe(self) -> bool:
        """No region's contact force exceeds its limit."""
        return not self.unsafe_regions

    @property
    def min_head_clearance(self) -> float:
        """Smallest robot clearance to the head (skull or face) [m]."""
        return min(self.min_clearance[r] for r in HEAD_REGIONS)


class SafetyMonitor:
    """Accumulates a :class:`SafetyReport` while a scene is simulated.

    Call :meth:`update` after each step (or each control period).
    """

    def __init__(self, model: mujoco.MjModel, handle: SceneHandle) -> None:
        self.model, self.handle = model, handle
        human_prefix_bodies = {b for b in range(model.nbody)
                               if model.body(b).name.startswith(HUMAN_PREFIX)}
        robot = _robot_bodies(model)
        held = {b for b in range(model.nbody) if model.body(b).name.startswith(PPE_PREFIX)}
        self._human = np.zeros(model.nbody, dtype=bool)
        self._human[list(human_prefix_bodies)] = True
        self._robot = np.zeros(model.nbody, dtype=bool)
        self._robot[list(robot)] = True
        self._ppe = np.zeros(model.nbody, dtype=bool)
        self._ppe[list(held)] = True
        self._head = handle.human.bodies["head"]
        self._torso = handle.human.bodies["torso"]
        sellion = model.site(HUMAN_PREFIX + "sellion").id
        self._face_x = float(model.site_pos[sellion][0]) - 0.05  # front of the head frame
        self._neck = self._neck_geoms()
        self._robot_geoms = [g for g in range(model.ngeom)
                             if self._robot[model.geom_bodyid[g]] and model.geom_group[g] == 3]
        self._human_geoms = [g for g in range(model.ngeom)
                             if self._human[model.geom_bodyid[g]] and model.geom_group[g] == 3]
        # Robot-person pairs; bounding spheres cull those that cannot be within
        # the search radius (most of them, most of the time) before mj_geomDistance.
        self._pairs = SpherePairs(model, self._nearby_pairs(), _SEARCH)
        # The same body masks per geom, for the contact arrays.
        self._human_geom = self._human[model.geom_bodyid]
        self._elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self._pusher_geom = {held: (self._robot | (self._ppe & held))[model.geom_bodyid]
                             for held in (False, True)}
        self._regions = {b: self._fixed_region(b) for b in human_prefix_bodies}
        # The regions a contact on each body can fall in, and per body the
        # lowest force peak and the highest clearance among them: a force at
        # or below the floor, or a distance at or above the ceiling, changes
        # no report and needs no region lookup.
        self._candidates = {b: self._possible_regions(b) for b in self._regions}
        self._floor = np.full(model.nbody, np.inf)
        self._ceiling = np.full(model.nbody, -np.inf)
        self._chest_z = 0.5 * (handle.subject.trunk_length - handle.subject.pelvis_height)
        self._robot_welds = np.array([eq for (grasper, _), eq in handle.welds.items()
                                      if grasper.startswith("robot/")], dtype=np.int64)
        self._tool_sites = [ids.tool_site for ids in handle.arms.values()]
        self.clearance = dict.fromkeys(REGIONS, _SEARCH)
        self.force = dict.fromkeys(REGIONS, 0.0)
        self._raise_floor()
        self._lower_ceiling()
        self.tool_speed = 0.0
        self.step_force = 0.0  # largest contact force of the last update [N]
        self._force6 = np.zeros(6)
        self._fromto = np.zeros(6)
        self._vel = np.zeros(6)

    def _neck_geoms(self) -> set[int]:
        """The torso's neck capsule: the torso geom that reaches highest."""
        geoms = [g for g in range(self.model.ngeom)
                 if self.model.geom_bodyid[g] == self._torso and self.model.geom_group[g] == 3]
        top = max(geoms, key=lambda g: self.model.geom_pos[g][2] + self.model.geom_size[g][1])
        return {top}

    def _nearby_pairs(self) -> list[tuple[int, int]]:
        # Robot geoms that can come near a person: the arms below the elbow and tools.
        arm_tips = [g for g in self._robot_geoms
                    if any(k in self.model.body(self.model.geom_bodyid[g]).name
                           for k in ("forearm", "wrist", "hand", "gripper", "finger", "suction"))]
        return [(r, h) for r in arm_tips for h in self._human_geoms]

    def _possible_regions(self, body: int) -> tuple[str, ...]:
        """The regions :meth:`region` can give for a point on ``body``."""
        if self._regions[body] is not None:
            return (self._regions[body],)
        if body == self._head:
            return ("face", "skull_forehead")
        return ("neck", "back_shoulders", "chest", "abdomen")

    def _fixed_region(self, body: int) -> str | None:
        """The region of a body other than the head and torso (None for those two)."""
        if body in (self._head, self._torso):
            return None
        name = self.model.body(body).name[len(HUMAN_PREFIX):]
        for key, region in _BODY_REGION.items():
            if name.endswith(key):
                return region
        return "pelvis"

    def region(self, data: mujoco.MjData, geom: int, point: np.ndarray) -> str:
        """The ISO/TS 15066 region of a point [m, world] on a human collision geom."""
        body = int(self.model.geom_bodyid[geom])
        fixed = self._regions.get(body)
        if fixed is not None:
            return fixed
        local = data.xmat[body].reshape(3, 3).T @ (point - data.xpos[body])
        if body == self._head:
            return "face" if local[0] > self._face_x else "skull_forehead"
        if geom in self._neck:
            return "neck"
        if local[0] < -0.02:
            return "back_shoulders"
        return "chest" if local[2] > self._chest_z else "abdomen"

    def update(self, data: mujoco.MjData, distances: bool = True) -> None:
        """Reads contacts, and clearances and tool speeds, of the current state.

        Args:
            data: The simulation, after a step.
            distances: Also measure clearances and tool speeds (the costly
                part: call every step for forces, with ``distances`` every
                few steps).
        """
        model = self.model
        self.step_force = 0.0
        n = data.ncon
        if n:
            contact = data.contact
            g1, g2 = contact.geom1[:n], contact.geom2[:n]
            # Pushers: the robot always, PPE only while the robot holds it
            # (PPE the robot does not hold is the person's own business).
            pusher = self._pusher_geom[self._held(data)]
            human_first = self._human_geom[g1] & pusher[g2]
            human_second = self._human_geom[g2] & pusher[g1]
            touching = np.flatnonzero(human_first | human_second)
            if touching.size:
                human_geoms = np.where(human_first, g1, g2)[touching]
                points = contact.pos[touching]
                forces = self._contact_forces(data, contact, touching)
                self.step_force = float(forces.max())
                # Floors only rise within the loop: a contact at or below its
                # body's floor now stays below it.
                bodies = model.geom_bodyid[human_geoms]
                for i in np.flatnonzero(forces > self._floor[bodies]).tolist():
                    force, geom = float(forces[i]), int(human_geoms[i])
                    if force > self._floor[bodies[i]]:
                        region = self.region(data, geom, points[i])
                        if force > self.force[region]:
                            self.force[region] = force
                            self._raise_floor()
        if not distances:
            return
        pairs = self._pairs
        for k in pairs.near(data):
            r, h = int(pairs.geom1[k]), int(pairs.geom2[k])
            distance = mujoco.mj_geomDistance(model, data, r, h, _SEARCH, self._fromto)
            if distance < _SEARCH and distance < self._ceiling[model.geom_bodyid[h]]:
                region = self.region(data, h, self._fromto[3:])
                if distance < self.clearance[region]:
                    self.clearance[region] = float(distance)
                    self._lower_ceiling()
        head = data.xpos[self._head]
        for site in self._tool_sites:
            if np.linalg.norm(data.site_xpos[site] - head) < NEAR_HEAD:
                mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, self._vel, 0)
                self.tool_speed = max(self.tool_speed, float(np.linalg.norm(self._vel[3:])))

    def _raise_floor(self) -> None:
        for body, regions in self._candidates.items():
            self._floor[body] = min(self.force[r] for r in regions)

    def _lower_ceiling(self) -> None:
        for body, regions in self._candidates.items():
            self._ceiling[body] = max(self.clearance[r] for r in regions)

    def _contact_forces(self, data: mujoco.MjData, contact, touching: np.ndarray) -> np.ndarray:
        """Norms of the normal and tangential forces [N] of some contacts.

        With elliptic cones a contact's force in its frame is its efc_force
        rows (what mj_contactForce copies); pyramidal cones need the decoding.
        """
        if self._elliptic:
            adr, dim = contact.efc_address[touching], contact.dim[touching]
            rows = adr[:, None] + _FIRST3
            use = (adr[:, None] >= 0) & (dim[:, None] > _FIRST3)
            f = np.where(use, data.efc_force[np.where(use, rows, 0)], 0.0)
            return np.sqrt(np.einsum("ij,ij->i", f, f))
        out = np.empty(touching.size)
        for i, k in enumerate(touching.tolist()):
            mujoco.mj_contactForce(self.model, data, k, self._force6)
            out[i] = np.linalg.norm(self._force6[:3])
        return out

    def _held(self, data: mujoco.MjData) -> bool:
        return bool(data.eq_active[self._robot_welds].any()) if self._robot_welds.size else False

    def report(self) -> SafetyReport:
        """The report so far."""
        unsafe = tuple(r for r in REGIONS if self.force[r] > ISO_TS_15066_LIMITS[r])
        return SafetyReport(FrozenMap(dict(self.clearance)),
                            FrozenMap(dict(self.force)), ISO_TS_15066_LIMITS,
                            self.tool_speed, unsafe)


def _robot_bodies(model: mujoco.MjModel) -> set[int]:
    out = set()
    for b in range(1, model.nbody):
        name = model.body(b).name
        if not name.startswith((HUMAN_PREFIX, PPE_PREFIX, BIN_PREFIX)):
            out.add(b)
    return out
