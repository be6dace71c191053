"""What one run builds once and hands down: compiled scenes, fitted items, IK, maps, cost fields.

A run (a study unit, a ``doffsim plan`` variant, a test) makes one
:class:`RunContext` where it starts and passes it to every stage that
builds a scene or solves IK; what the context keeps dies with it, so a
reader sees who fills it (the stages, through its methods) and when it is
gone (when the run drops it). No module keeps compiled models, IK solves or
loaded maps of its own. Everything a context hands out is what a fresh
build gives, bit for bit (a scene is a copy of the one it compiled), so
results never depend on what a run built before; only the time does.

The disk caches under ``$DOFFSIM_CACHE`` (coacd hulls, reachability maps)
are a different thing: files, kept across runs.

Every stage that takes ``context=None`` makes a fresh context of its own
when given none.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping

from doffsim.ergonomics.cost_field import COST_FIELD_DIMS, RebaCostField
from doffsim.ergonomics.posture import DEFAULT_NEUTRAL_TOLERANCE_DEG
from doffsim.ergonomics.reba import RebaPosture
from doffsim.errors import InvalidValueError
from doffsim.human.anthropometry import Anthropometry
from doffsim.ik.arm import ArmIK
from doffsim.ik.reachability import DEFAULT_SETTINGS, ReachabilityMap, build_reachability_map
from doffsim.ppe import PpeDesign, build_ppe, person_ties
from doffsim.robot import names as robot_names
from doffsim.robot.baxter import check_tools
from doffsim.scene.build import Scene, build_scene, resolve_subject
from doffsim.scene.tasks import TASK_TOOLS
from doffsim.stance import Stance
from doffsim.validation import BoundedMemo

#: Compiled scenes a context keeps (each a few MB); a study unit builds 4-5
#: distinct ones, and the support pipeline tries up to 16 stances.
SCENE_CAPACITY = 8


class RunContext:
    """The caches of one run (see the module docstring).

    Args:
        scene_capacity: Compiled scenes kept, the least recently used
            dropped first.
    """

    def __init__(self, scene_capacity: int = SCENE_CAPACITY) -> None:
        if isinstance(scene_capacity, bool) or not isinstance(scene_capacity, int) or (
                scene_capacity < 0):
            raise InvalidValueError(
                f"scene_capacity must be an integer >= 0; got {scene_capacity!r}")
        self.scene_capacity = scene_capacity
        self._scenes = BoundedMemo(scene_capacity)
        self._designs: dict[tuple[str, Anthropometry], PpeDesign] = {}
        self._ik: dict[tuple[tuple[str, str], ...], ArmIK] = {}
        self._maps: dict[tuple, ReachabilityMap] = {}
        self._fields: dict[tuple[str, ...], RebaCostField] = {}
        #: Scenes compiled (not handed out from the kept ones), for the record.
        self.compiled = 0

    def scene(self, subject: Anthropometry | str | object,
              stance: Stance | str | tuple[float, float, float], ppe: str | None = None,
              tools: Mapping[str, str] | None = None) -> Scene:
        """The scene of :func:`doffsim.scene.build.build_scene`, its model a copy of the kept one.

        Compiled once per arguments (while kept); each call gets its own copy
        of the model (the handle is immutable and shared), so a caller's
        changes to its model reach nobody else.
        """
        anthropometry = resolve_subject(subject)
        stance = Stance.parse(stance)
        chosen = check_tools(tools if tools is not None else TASK_TOOLS.get(ppe))
        # repr keeps -0.0 apart from 0.0 (the scene's frame would differ in sign).
        key = (anthropometry, tuple(repr(float(v)) for v in stance), ppe,
               tuple(sorted(chosen.items())))
        kept = self._scenes.get(key)
        if kept is None:
            design = self.ppe_design(ppe, anthropometry) if ppe is not None else None
            kept = build_scene(anthropometry, stance, ppe, chosen, design=design)
            self.compiled += 1
            self._scenes.put(key, kept)
        return Scene(copy.copy(kept.model), kept.handle)

    def ppe_design(self, name: str, anthropometry: Anthropometry) -> PpeDesign:
        """The item fitted to a subject (:func:`doffsim.ppe.build_ppe`), fitted once.

        The same design is handed out each time; composing a scene copies its spec.
        """
        key = (name, resolve_subject(anthropometry))
        if key not in self._designs:
            self._designs[key] = build_ppe(name, key[1])
        return self._designs[key]

    def person_ties(self, name: str, anthropometry: Anthropometry) -> frozenset[str]:
        """The item's ties that fasten it to the person (:func:`doffsim.ppe.person_ties`)."""
        return person_ties(self.ppe_design(name, anthropometry))

    def arm_ik(self, tools: Mapping[str, str] | None = None) -> ArmIK:
        """The run's IK of Baxter's arms for a tool choice, with its remembered solves."""
        chosen = check_tools(tools)
        key = tuple(sorted(chosen.items()))
        if key not in self._ik:
            self._ik[key] = ArmIK(chosen)
        return self._ik[key]

    def reachability_map(self, tools: Mapping[str, str] | None = None,
                         arms: tuple[str, ...] = robot_names.ARMS) -> ReachabilityMap:
        """The default reachability map of some arms (read from the disk cache once per run)."""
        chosen = check_tools(tools)
        arms = tuple(arms)
        key = (tuple(sorted(chosen.items())), arms)
        if key not in self._maps:
            self._maps[key] = build_reachability_map(chosen, DEFAULT_SETTINGS, arms=arms)
        return self._maps[key]

    def reba_cost_field(self, dims: tuple[str, ...] = COST_FIELD_DIMS) -> RebaCostField:
        """The smoothed REBA cost field over ``dims`` (neutral context), built once (~0.15 s)."""
        dims = tuple(dims)
        if dims not in self._fields:
            self._fields[dims] = RebaCostField.build(dims, RebaPosture(),
                                                     DEFAULT_NEUTRAL_TOLERANCE_DEG)
        return self._fields[dims]


def context_or_new(context: RunContext | None) -> RunContext:
    """``context``, or a fresh one for a call made outside a run.

    Raises:
        InvalidValueError: For anything that is not a RunContext.
    """
    if context is None:
        return RunContext()
    if not isinstance(context, RunContext):
        raise InvalidValueError(f"context must be a RunContext; got {type(context).__name__}")
    return context
