"""Saving and loading plans: one ``.npz`` file, no pickle.

A :class:`~doffsim.plan.Plan` is kept the way demonstrations are
(``doffsim.demo.io``; the machinery is shared, :mod:`doffsim.npzio`): a zip
written by ``np.savez_compressed``, read by ``np.load`` with
``allow_pickle=False``, written atomically (temporary file, ``os.fsync``,
``os.replace``).

File layout:

* ``header.json`` — uint8 array, the UTF-8 bytes of a JSON object:

  - ``schema``: ``"doffsim.plan"``;
  - ``schema_version``: integer, :data:`SCHEMA_VERSION`;
  - ``doffsim_version``: the doffsim that wrote the file;
  - ``task``: the PPE item (one of ``doffsim.ppe.PPE_ITEMS``);
  - ``variant``: ``"transfer"`` or ``"support"``;
  - ``subject``: ``{"name", "seed", "anthropometry": {<every Anthropometry
    field>}, "style": {"speed", "pause", "noise", "tremor"}}`` (as in
    demonstration files);
  - ``stance``: ``{"x", "y", "theta"}`` [m, m, rad];
  - ``tools``: ``{<arm>: <tool>}``, e.g. ``{"left": "gripper", "right":
    "suction"}``;
  - ``segment``: integer >= 0, the demonstration's manipulation segment;
  - ``joint_names``: the columns of ``human_qpos``
    (``doffsim.human.names.JOINTS``); ``robot_joint_names``: the columns of
    ``robot_qpos`` (:data:`doffsim.plan.ROBOT_JOINTS`). Both must be this
    doffsim's, in its order;
  - ``events``: list of ``{"time", "grasper", "site", "part", "action"}``
    (as demonstrations' ``grasp_events``), times [s] on the plan's clock;
  - ``costs``: object of finite numbers, the optimiser's terms by name;
    ``scores``, ``safety``, ``checks``: objects of finite numbers, the
    typed results of :mod:`doffsim.plan.scores` by their file names
    (``"lambda"``, ``"E_reba"``, ``"E_rula"``, ``"MS"``, ``"S"``,
    ``"duration"``; ``"min_clearance:<region>"``, ``"peak_force:<region>"``,
    ``"max_tool_speed_near_head"``, ``"safe"``; ``"off_body"``,
    ``"robot_penetration"``, ...), empty before execution;
  - ``feasible``: ``true`` or ``false``;
  - ``opened_ties``: list of tie names released before the execution starts
    (optional; absent in files of older doffsims: none);
  - ``units``: :data:`UNITS`, ``{"time": "s", "angles": "rad", "lengths":
    "m", "mass": "kg", "force": "N"}`` (files are always in these units).

* ``times`` (n,), ``human_qpos`` (n, 28), ``robot_qpos`` (n, 14),
  ``history`` (k,): float64.

Schema-version policy (as for demonstrations): ``schema_version`` is an
integer, 1 for this layout. It goes up by one whenever a change would make
an older reader misread a file (a field or array removed, renamed or given a
new meaning or unit). Adding header fields or arrays that older readers can
ignore does not change it; readers ignore header fields and entries they do
not know. A reader loads every version up to its own (converting older
layouts) and rejects a newer one with an error asking for a newer doffsim.

Loading checks the file completely (see :func:`load_plan`) and builds the
:class:`~doffsim.plan.Plan`, whose own checks then run; every problem
raises :class:`~doffsim.errors.InvalidValueError` naming the file, the
entry and the problem.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from doffsim import npzio
from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.human.names import JOINTS
from doffsim.npzio import HEADER_ENTRY, Header
from doffsim.paths import check_output_path
from doffsim.plan.plan import ROBOT_JOINTS, Plan
from doffsim.plan.scores import (
    checks_from_numbers,
    checks_to_numbers,
    safety_from_numbers,
    safety_to_numbers,
    scores_from_numbers,
    scores_to_numbers,
)
from doffsim.ppe import PPE_ITEMS
from doffsim.scene.grasp import GRASP_ACTIONS, GRASPERS, GraspEvent
from doffsim.stance import Stance

SCHEMA = "doffsim.plan"
#: The layout this doffsim writes and the newest one it reads (see the module docstring).
SCHEMA_VERSION = 1
#: Units of every file (fixed; recorded in the header so a reader can check).
UNITS = {"time": "s", "angles": "rad", "lengths": "m", "mass": "kg", "force": "N"}
ARRAY_ENTRIES = ("times", "human_qpos", "robot_qpos", "history")
#: The header objects of numbers, one per :class:`~doffsim.plan.Plan` field.
NUMBER_FIELDS = ("costs", "scores", "safety", "checks")
#: The kind of file, as messages name it.
_KIND = "plan"


def save_plan(plan: Plan, path: str | os.PathLike[str]) -> Path:
    """Writes a plan to one ``.npz`` file, atomically.

    The file is written to a temporary file in the same folder and moved
    over ``path`` with ``os.replace``, so ``path`` is either the old file or
    the complete new one, never a partial file. No suffix is added: name the
    file ``*.npz`` by convention.

    Args:
        plan: The plan.
        path: Where to write it.

    Returns:
        The path written.

    Raises:
        InvalidValueError: If ``plan`` is not a Plan, holds a value a plan
            file cannot (a non-finite cost, score, safety or check value; an
            unknown task, grasper or action, an empty site or part: a file
            with them would not load), or the file cannot be written
            (missing folder, permissions, full disk).
    """
    if not isinstance(plan, Plan):
        raise InvalidValueError(f"save_plan needs a Plan; got {type(plan).__name__}")
    path = check_output_path(path, "plan file")
    try:
        _check_names(plan.task, plan.events)
    except DoffsimError as exc:
        raise InvalidValueError(f"cannot save the plan to {path}: {exc}") from exc
    for name, numbers in _numbers(plan).items():
        for key, value in numbers.items():
            if not math.isfinite(value):
                raise InvalidValueError(
                    f"cannot save the plan to {path}: {name}[{key!r}] is {value}; a plan file "
                    "holds only finite numbers"
                )
    arrays = {
        HEADER_ENTRY: npzio.header_array(plan_header(plan)),
        "times": plan.times,
        "human_qpos": plan.human_qpos,
        "robot_qpos": plan.robot_qpos,
        "history": plan.history,
    }
    # Every array is float64 (Plan converts them): nothing is pickled.
    return npzio.write_npz(_KIND, path, arrays)


def plan_header(plan: Plan) -> dict[str, Any]:
    """The JSON header of a plan's file (see the module docstring)."""
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "doffsim_version": npzio.doffsim_version(),
        "task": plan.task,
        "variant": plan.variant,
        "subject": npzio.subject_to_header(plan.subject),
        "stance": plan.stance._asdict(),
        "tools": dict(plan.tools),
        "segment": plan.segment,
        "joint_names": list(JOINTS),
        "robot_joint_names": list(ROBOT_JOINTS),
        "events": [{**e._asdict(), "time": float(e.time)} for e in plan.events],
        **_numbers(plan),
        "feasible": plan.feasible,
        "opened_ties": list(plan.opened_ties),
        "units": dict(UNITS),
    }


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """Reads and checks a plan written by :func:`save_plan`.

    Checked, each with its own message: the file exists and is a complete
    npz (zip) file; every entry reads (not truncated, no pickled objects);
    ``header.json`` is present, UTF-8 JSON (no NaN/Infinity, no duplicate
    keys) holding an object with the right ``schema``, a ``schema_version``
    this doffsim reads, the units of :data:`UNITS` and every field with the
    right type (the numbers finite); the joint names are this doffsim's, in
    its order; the task, the graspers and the actions of the events are
    known; the subject's anthropometry and style pass their own checks
    (their errors chained); the arrays ``times``, ``human_qpos``,
    ``robot_qpos`` and ``history`` are present and real-valued, ``times``
    and ``history`` one-dimensional; then everything
    :class:`~doffsim.plan.Plan` checks (variant, arms and tools, segment,
    shapes, finiteness, strictly increasing times, events within the times).

    Args:
        path: The ``.npz`` file.

    Raises:
        InvalidValueError: Naming the file, the entry and the problem.
    """
    path = npzio.check_path(path)
    entries = npzio.read_entries(_KIND, path)
    where = npzio.file_label(_KIND, path)
    header = npzio.read_header(_KIND, where, entries, SCHEMA, SCHEMA_VERSION, UNITS)
    # Version 1 is the only layout so far; older layouts would be converted here.
    fields = _plan_fields(where, header, entries)
    try:
        _check_names(fields["task"], fields["events"])
        # Plan's time check takes differences, which overflow (to inf, still
        # > 0, so correctly accepted) for times near ±1.8e308 s.
        with np.errstate(over="ignore", invalid="ignore"):
            return Plan(**fields)
    except DoffsimError as exc:
        raise InvalidValueError(f"{where}: {exc}") from exc


def _plan_fields(
    where: str, header: dict[str, Any], entries: dict[str, np.ndarray]
) -> dict[str, Any]:
    """The Plan's fields from the header and the arrays (types checked)."""
    h = Header(where)
    task = h.get(header, "task", str, "task")
    variant = h.get(header, "variant", str, "variant")
    subject = npzio.subject_from_header(h, header)
    stance = Stance(**h.numbers(h.get(header, "stance", dict, "stance"), Stance._fields, "stance"))
    tools_obj = h.get(header, "tools", dict, "tools")
    tools = {arm: h.get(tools_obj, arm, str, f"tools.{arm}") for arm in tools_obj}
    segment = h.get(header, "segment", int, "segment")
    for key, expected, array in (
        ("joint_names", JOINTS, "human_qpos"),
        ("robot_joint_names", ROBOT_JOINTS, "robot_qpos"),
    ):
        names = h.strings(header, key, key)
        if names != expected:
            raise InvalidValueError(
                f"{where}: header field {key!r} lists the columns of {array!r} as "
                f"{', '.join(names) or '(none)'}; this doffsim reads {', '.join(expected)}, "
                "in that order"
            )
    events = tuple(
        GraspEvent(*e) for e in h.events(header, "events", GraspEvent._fields, finite_times=True)
    )
    numbers = {name: h.number_map(header, name, name) for name in NUMBER_FIELDS}
    typed = {
        "costs": numbers["costs"],
        "scores": scores_from_numbers(numbers["scores"], f"{where}: header field 'scores'"),
        "safety": safety_from_numbers(numbers["safety"], f"{where}: header field 'safety'"),
        "checks": checks_from_numbers(numbers["checks"], f"{where}: header field 'checks'"),
    }
    feasible = h.get(header, "feasible", bool, "feasible")
    opened_ties = tuple(h.strings(header, "opened_ties", "opened_ties")) if (
        "opened_ties" in header) else ()
    arrays = {name: npzio.array_entry(where, entries, name) for name in ARRAY_ENTRIES}
    for name, shape in (("times", "(n,)"), ("history", "(k,)")):
        if arrays[name].ndim != 1:
            raise InvalidValueError(
                f"{where}: entry {name!r} must have shape {shape}; got shape {arrays[name].shape}"
            )
    return dict(
        task=task,
        variant=variant,
        subject=subject,
        stance=stance,
        tools=tools,
        segment=segment,
        times=arrays["times"],
        human_qpos=arrays["human_qpos"],
        robot_qpos=arrays["robot_qpos"],
        events=events,
        **typed,
        feasible=feasible,
        history=arrays["history"],
        opened_ties=opened_ties,
    )


def _numbers(plan: Plan) -> dict[str, dict[str, float]]:
    """The plan's ``costs`` and typed results as the file's objects of named numbers."""
    return {"costs": dict(plan.costs), "scores": scores_to_numbers(plan.scores),
            "safety": safety_to_numbers(plan.safety), "checks": checks_to_numbers(plan.checks)}


def _check_names(task: object, events: Iterable[GraspEvent]) -> None:
    """Rejects names a plan file cannot hold (checked here: Plan does not check them).

    Raises:
        UnknownNameError: For an unknown task or grasper, listing the valid names.
        InvalidValueError: For an unknown action or an empty (or non-string) site or part.
    """
    if not isinstance(task, str) or task not in PPE_ITEMS:
        raise unknown_name("task (PPE item)", task, PPE_ITEMS)
    for i, event in enumerate(events):
        if not isinstance(event.grasper, str) or event.grasper not in GRASPERS:
            raise unknown_name(f"events[{i}].grasper", event.grasper, GRASPERS)
        if not isinstance(event.action, str) or event.action not in GRASP_ACTIONS:
            raise InvalidValueError(
                f"events[{i}].action {event.action!r} is not valid. "
                f"Valid: {', '.join(GRASP_ACTIONS)}"
            )
        for name in ("site", "part"):
            value = getattr(event, name)
            if not isinstance(value, str) or not value:
                raise InvalidValueError(
                    f"events[{i}].{name} must be a non-empty string; got {value!r}"
                )
