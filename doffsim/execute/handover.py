"""The person's set-up step in the full scene: reach, grip, bring the part to the waiting tools.

What the person does is :class:`doffsim.process.setup.SetupStep`; this
module has them do it in the execution's scene, by mink IK
(:class:`doffsim.ik.human.HumanIK`) and the servos, with every contact. The
robot's tools come first, to where the part is to be presented (the
planners plan from there), and the plan's clock stops at a tool's planned
grasp of the part:

1. **Reach** (:data:`REACH_SECONDS`, :data:`TAKE_SECONDS`): each hand out
   in front of its grip on the item, then onto it, corrected from where it
   ended if it missed (as the demonstrations' grasps are); the grip closes.
2. **Present** (:data:`PRESENT_SECONDS`): the hands bring the part to the
   waiting tools, corrected (as a person corrects by sight and touch) until
   the robot's sites are within :data:`PRESENT_TOLERANCE` of where the
   presented part puts them, or :data:`CORRECTIONS` tries are spent.
3. **Hand-over**: a tool's grasp closes when the part's site is within
   :data:`HANDOVER_REACH` of the tool or the tool touches the part (the site
   within :data:`CONTACT_REACH`), never before; it waits for that as the
   plan runs on, and fails if it never comes. When every tool has it the
   person lets go and withdraws (down and out, then to the plan's posture,
   :data:`RETURN_SECONDS`) while the robot holds still
   (:data:`WITHDRAW_SECONDS`, the plan's clock paused again).

:class:`Handover` holds the hand-over's state for
:class:`doffsim.execute.execution._PlanRunner`.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from doffsim import geometry
from doffsim.demo.steps import at_site, evaluate_pose, minimum_jerk, palm_rotation
from doffsim.human.names import grasp_site
from doffsim.ik.human import HandTarget, HumanIK
from doffsim.process.person_steps import RETURN_SECONDS
from doffsim.process.setup import SetupStep
from doffsim.scene.grasp import GraspEvent, grasp, grasper_names, release
from doffsim.scene.handle import SceneHandle, descends
from doffsim.scene.names import HUMAN_PREFIX, PPE_PREFIX
from doffsim.stance import stance_to_world

#: The hands' reach from where they wait to :data:`APPROACH_STANDOFF` out
#: from their grips [s] (a deliberate reach of ~0.5 m; a doffsim choice, as
#: the scripts' moves), then onto the grips, :data:`GRIP_STANDOFF` out (the
#: palm's site is inside the hand; the scripts' two-stage reach).
REACH_SECONDS = 1.0
TAKE_SECONDS = 0.5
APPROACH_STANDOFF = 0.08
GRIP_STANDOFF = 0.015
#: Bringing the part out to the tools [s] (a few centimetres, carefully).
PRESENT_SECONDS = 1.0
#: A tool takes the presented part only this close to its site [m]: the
#: suction cup's seal or the jaws round the hem (tighter than a plan's
#: grasp tolerance, so that the grasp cannot close on a part not brought).
HANDOVER_REACH = 0.02
#: How close to its presented position the part must come [m].
PRESENT_TOLERANCE = 0.005
#: The robot holds still after it has the part while the person's hands
#: withdraw [s] (the return to the plan's posture; a hand-over's courtesy,
#: so that the removal does not sweep the tool through the hands).
WITHDRAW_SECONDS = RETURN_SECONDS
#: The hands' first move after letting go, down and out to the side [m]
#: (a joint-space return from a raised arm swings the hand forward, into
#: the robot's arm; the grips are taken from below or beside the part).
WITHDRAW_DOWN = 0.10
WITHDRAW_OUT = 0.06
#: After the set-up the tools wait this long more for the part [s]; then
#: their grasps fail, the person lets go and the robot goes on (a doffsim
#: choice: a hand-over that has not happened in a second will not).
HANDOVER_WAIT = 1.0
#: A tool that touches the part takes it if its site is within this [m]
#: (the cup seals on the flat visor wherever it lands near the site; the
#: jaws take the hem they touch).
CONTACT_REACH = 0.06
#: Corrections of a reach that missed its grip or a presentation short of
#: its place, and each one's time [s].
CORRECTIONS = 3
CORRECTION_SECONDS = 0.4
#: The hands' grip tolerance [m] (the demonstrations' 3 cm and servo lag).
GRIP_REACH = 0.04
#: Weight of the palm's orientation against its position in the IK [1/rad
#: vs 1/m], loose for the reach (any grip on an edge will do) and the
#: presentation alike: holding the hand's turn exactly cost the arm 3-4 cm
#: of the move near the face (the wrist at its range's end, measured for
#: p50-male at 0.5); the corrections then bring the robot's sites to place.
PALM_COST = 0.05


def _stance_from_world(handle: SceneHandle) -> np.ndarray:
    return np.linalg.inv(stance_to_world(handle.stance))


def reach_posture(model: mujoco.MjModel, data: mujoco.MjData, handle: SceneHandle,
                  setup: SetupStep, ik: HumanIK, q_from: np.ndarray,
                  standoff: float = GRIP_STANDOFF) -> np.ndarray:
    """The person's joints with each hand ``standoff`` [m] out from its grip (28,).

    The palm faces along the grip's z axis (into the part), as the
    demonstrations' grasps (``doffsim.demo.steps.palm_rotation``).
    """
    T = _stance_from_world(handle)
    hands = {}
    for side, site in setup.grips.items():
        goal, approach = evaluate_pose(at_site(site, (0.0, 0.0, -standoff)), model, data, T)
        hands[side] = HandTarget(goal, palm_rotation(side, approach), PALM_COST)
    return ik.solve(q_from, hands, posture=q_from, max_iterations=400).q


def presented_pose(model: mujoco.MjModel, data: mujoco.MjData, setup: SetupStep) -> np.ndarray:
    """Where the part is to be presented, from where it is now (worn) (4, 4) [m, world]."""
    part = model.body(PPE_PREFIX + setup.part).id
    T_world_body = geometry.from_pos_mat(*_body_pose(model, data, HUMAN_PREFIX + setup.body))
    return setup.present(geometry.from_pos_mat(data.xpos[part], data.xmat[part]), T_world_body)


def _body_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str):
    body = model.body(name).id
    return data.xpos[body], data.xmat[body]


def present_posture(model: mujoco.MjModel, data: mujoco.MjData, handle: SceneHandle,
                    setup: SetupStep, ik: HumanIK, q_from: np.ndarray,
                    T_world_goal: np.ndarray) -> np.ndarray:
    """The person's joints that bring the gripped part to ``T_world_goal`` (28,).

    The grips are firm, so the part moves with the hands: each hand's goal
    is where it must be for the part to be at the goal, given where it holds
    the part now. The servo targets ``q_from`` are corrected by the hands'
    remaining error (so that the arms' sag under load stays what it was).
    """
    part = model.body(PPE_PREFIX + setup.part).id
    T_world_part = geometry.from_pos_mat(data.xpos[part], data.xmat[part])
    T_stance_world = _stance_from_world(handle)
    move = T_world_goal @ geometry.inverse(T_world_part)  # the part's move, world frame
    hands = {}
    for side in setup.grips:
        site = handle.human.grasp_sites[side]
        T_now = T_stance_world @ geometry.from_pos_mat(data.site_xpos[site], data.site_xmat[site])
        T_goal = T_stance_world @ move @ geometry.inverse(T_stance_world) @ T_now
        T_target = ik.site_pose(q_from, grasp_site(side))  # where the servos aim now
        position = T_target[:3, 3] + T_goal[:3, 3] - T_now[:3, 3]
        rotation = T_goal[:3, :3] @ T_now[:3, :3].T @ T_target[:3, :3]
        hands[side] = HandTarget(position, rotation, PALM_COST)
    return ik.solve(q_from, hands, posture=q_from, max_iterations=400).q


def present_error(model: mujoco.MjModel, data: mujoco.MjData, handle: SceneHandle,
                  setup: SetupStep, T_world_goal: np.ndarray) -> float:
    """Largest distance of the robot's sites from where the presented part puts them [m]."""
    part = model.body(PPE_PREFIX + setup.part).id
    T_world_part = geometry.from_pos_mat(data.xpos[part], data.xmat[part])
    sites = handle.ppe_item.grasp_sites
    error = 0.0
    for name in setup.robot_sites.values():
        s = sites[name]
        goal = T_world_goal @ geometry.inverse(T_world_part) @ np.append(data.site_xpos[s], 1.0)
        error = max(error, float(np.linalg.norm(goal[:3] - data.site_xpos[s])))
    return error


def grip_gaps(model: mujoco.MjModel, data: mujoco.MjData, handle: SceneHandle,
              setup: SetupStep) -> dict[str, float]:
    """Hand side -> distance from its grasp site to its grip [m]."""
    mujoco.mj_kinematics(model, data)
    sites = handle.ppe_item.grasp_sites
    return {side: float(np.linalg.norm(data.site_xpos[handle.human.grasp_sites[side]]
                                       - data.site_xpos[sites[site]]))
            for side, site in setup.grips.items()}


def tool_gaps(model: mujoco.MjModel, data: mujoco.MjData, handle: SceneHandle,
              setup: SetupStep) -> dict[str, float]:
    """Robot arm -> distance from its tool to the site it takes [m]."""
    mujoco.mj_kinematics(model, data)
    sites = handle.ppe_item.grasp_sites
    return {arm: float(np.linalg.norm(data.site_xpos[handle.arms[arm].tool_site]
                                      - data.site_xpos[sites[site]]))
            for arm, site in setup.robot_sites.items()}


def tool_geoms(model: mujoco.MjModel, arm: str, tool: str) -> np.ndarray:
    """Geom ids of an arm's tool: its grasper body and the bodies below it (fingers, cup)."""
    root = model.body(grasper_names(f"robot/{arm}", tool)[0]).id
    bodies = [b for b in range(model.nbody) if descends(model, b, root)]
    return np.flatnonzero(np.isin(model.geom_bodyid, bodies))


class Handover:
    """The hand-over's state while the plan runs (see the module docstring).

    Args:
        model: The execution's scene.
        handle: Its handle.
        tools: Robot arm -> its tool.
        setup: The set-up step.
    """

    def __init__(self, model: mujoco.MjModel, handle: SceneHandle, tools: Mapping[str, str],
                 setup: SetupStep) -> None:
        self.part_geoms = np.flatnonzero(
            model.geom_bodyid == model.body(PPE_PREFIX + setup.part).id)
        self.tool_geoms = {arm: tool_geoms(model, arm, tools[arm]) for arm in setup.robot_sites}
        self.setup = setup
        self.q_hold = self.q_withdrawn = np.zeros(0)  # set by set_up
        self.holding = False  # the person holds the part out
        self.presented = False  # the person's set-up is over (whether it got hold or not)
        self.setup_due = False  # the tools wait at the part for the set-up (robot first)
        self.waiting: dict[str, GraspEvent] = {}  # arm -> its planned grasp, not closed yet
        self.given_up: list[GraspEvent] = []  # grasps that never had the part
        self.closed: dict[str, float] = {}  # arm -> when its grasp closed [s, execution clock]
        self.released_at: float | None = None  # when the person let go [s, execution clock]
        self.pause = 0.0  # [s] the robot is to hold still for (the runner takes it)
        self.events: list[GraspEvent] = []  # the person's and the tools' hand-over events

    def set_up(self, q_hold: np.ndarray, q_withdrawn: np.ndarray, holding: bool) -> None:
        """The set-up is over: the posture the part is held out in, the hands' withdrawal."""
        self.q_hold, self.q_withdrawn = np.asarray(q_hold, float), np.asarray(q_withdrawn, float)
        self.holding, self.presented = holding, True

    def takes(self, event: GraspEvent) -> bool:
        """Whether ``event`` is a tool's grasp of the presented part (it then waits).

        The first such grasp calls for the set-up (``setup_due``): the tools
        wait where the part is to be while the person brings it to them.
        """
        arm = event.grasper.split("/")[1]
        if not (event.action == "grasp" and event.grasper.startswith("robot/")
                and self.setup.robot_sites.get(arm) == event.site and arm not in self.closed):
            return False
        if self.presented and not self.holding:
            return False  # nobody presents it: the grasp as planned
        if not self.presented:
            self.setup_due = True
        self.waiting[arm] = event
        return True

    def touching(self, data: mujoco.MjData, arm: str) -> bool:
        """Whether the arm's tool is in contact with the part now."""
        n = data.ncon
        if not n:
            return False
        g1, g2 = data.contact.geom1[:n], data.contact.geom2[:n]
        tool, part = self.tool_geoms[arm], self.part_geoms
        return bool(np.any((np.isin(g1, tool) & np.isin(g2, part))
                           | (np.isin(g2, tool) & np.isin(g1, part))))

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, handle: SceneHandle,
               t: float) -> None:
        """Closes the waiting grasps that have the part; lets go once every tool has it.

        A tool has the part when it touches it or its site is within
        :data:`HANDOVER_REACH`. ``t``: now, on the execution's clock [s].
        """
        if self.waiting and self.holding:
            gaps = tool_gaps(model, data, handle, self.setup)
            for arm in [a for a in self.waiting
                        if gaps[a] <= HANDOVER_REACH
                        or (gaps[a] <= CONTACT_REACH and self.touching(data, a))]:
                event = self.waiting.pop(arm)
                grasp(data, event.grasper, event.site, max_distance=CONTACT_REACH)
                self.closed[arm] = t
                self.events.append(event._replace(time=t))
        if (self.holding and self.released_at is None
                and set(self.closed) == set(self.setup.robot_sites)):
            self.let_go(data, t)
            self.pause = WITHDRAW_SECONDS

    def let_go(self, data: mujoco.MjData, t: float) -> None:
        """The person's hands open at ``t`` [s, execution clock] (recorded as releases)."""
        for side, site in self.setup.grips.items():
            release(data, f"human/{side}")
            self.events.append(GraspEvent(t, f"human/{side}", site, self.setup.part, "release"))
        self.released_at = t

    def give_up(self, data: mujoco.MjData, t: float) -> None:
        """The tools never had the part: their grasps fail, the person lets go and withdraws."""
        self.given_up += list(self.waiting.values())
        self.waiting.clear()
        self.let_go(data, t)
        self.pause = WITHDRAW_SECONDS

    def human_target(self, t: float, q_plan: np.ndarray) -> np.ndarray:
        """The person's servo target at ``t`` [s, execution clock]: holding, returning, planned.

        The return: the hands first withdraw down and out (``q_withdrawn``,
        half of :data:`RETURN_SECONDS`), then go to the plan's posture.
        """
        if not self.holding:
            return q_plan
        if self.released_at is None:
            return self.q_hold
        tau = (t - self.released_at) / RETURN_SECONDS
        if tau < 0.5:
            return self.q_hold + minimum_jerk(2.0 * tau) * (self.q_withdrawn - self.q_hold)
        s = minimum_jerk(2.0 * tau - 1.0)
        return self.q_withdrawn + s * (q_plan - self.q_withdrawn)

    def failed(self) -> tuple[GraspEvent, ...]:
        """The tools' grasps that never had the part."""
        return (*self.given_up, *self.waiting.values())


def withdrawn_posture(handle: SceneHandle, setup: SetupStep, ik: HumanIK,
                      q_from: np.ndarray) -> np.ndarray:
    """The person's joints with the hands drawn back to the body from ``q_from`` (28,).

    Each hand :data:`WITHDRAW_DOWN` down and :data:`WITHDRAW_OUT` out to its
    side (the stance frame), from where the servo targets put it: out from
    under the edge it held and out of the tools' way before the arms go down.
    """
    hands = {}
    for side in setup.grips:
        T = ik.site_pose(q_from, grasp_site(side))
        out = WITHDRAW_OUT if side == "left" else -WITHDRAW_OUT  # the stance's y: left
        hands[side] = HandTarget(T[:3, 3] + np.array([0.0, out, -WITHDRAW_DOWN]))
    return ik.solve(q_from, hands, posture=q_from, max_iterations=400).q


def grip_events(setup: SetupStep, t: float) -> list[GraspEvent]:
    """The person's grip on each of the set-up's sites at ``t`` [s] (for the record)."""
    return [GraspEvent(t, f"human/{side}", site, setup.part, "grasp")
            for side, site in setup.grips.items()]


def close_grips(data: mujoco.MjData, setup: SetupStep) -> None:
    """The person's hands take their grips (raises GraspError beyond :data:`GRIP_REACH`)."""
    for side, site in setup.grips.items():
        grasp(data, f"human/{side}", site, max_distance=GRIP_REACH)
