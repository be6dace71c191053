"""Importing recorded demonstrations from CSV (motion capture, Kinect pipelines...).

Layout of the frames file: comma-separated, UTF-8 (a byte-order mark is
allowed), one header row then one row per frame. Blank lines and lines
starting with ``#`` are skipped; cells and column names are stripped of
surrounding spaces. Columns, in any order, each at most once:

* ``time`` (required): frame time [s], strictly increasing.
* ``<joint>``: one column per recorded human joint, named as in
  ``doffsim.human.names.JOINTS`` (e.g. ``left_elbow_flexion``). Angles are
  in ``angle_unit`` (``"rad"`` or ``"deg"``); the root slides ``root_x``,
  ``root_y`` and ``root_z`` are lengths, in ``length_unit``. Any subset of
  the joints may be given; the missing ones are 0 (neutral). Sign
  conventions are those of ``doffsim.human.names``.
* ``<part>.x``, ``<part>.y``, ``<part>.z``, ``<part>.qw``, ``<part>.qx``,
  ``<part>.qy``, ``<part>.qz``: the world pose of a PPE part (body,
  unprefixed, e.g. ``band``): position in ``length_unit`` and orientation as
  a quaternion, scalar first (w, x, y, z). All seven columns of a part must
  be present. Quaternions are normalised on import; a norm further than
  :data:`QUATERNION_NORM_TOLERANCE` from 1 is rejected as a broken
  recording.

Example::

    time,lumbar_flexion,left_elbow_flexion,band.x,band.y,band.z,band.qw,band.qx,band.qy,band.qz
    0.00,0.0,10.0,0.60,0.00,1.65,1,0,0,0
    0.02,0.5,12.5,0.60,0.00,1.66,0.9999,0,0.0105,0

Grasp events come from an optional second file with the header row
``time,grasper,site,part,action`` (any column order): time [s] on the same
clock as the frames; grasper one of ``doffsim.scene.grasp.GRASPERS``
(``human/left``...); site and part unprefixed PPE names (the part must be
one of the frames file's parts); action ``grasp`` or ``release``; rows in
time order.

Error messages name rows by their line number in the file (the header row
is line 1).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np

from doffsim.demo.subjects import subject_from_name
from doffsim.demo.types import Demonstration, Subject
from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.human.names import JOINTS
from doffsim.npzio import check_path
from doffsim.paths import is_regular_file
from doffsim.scene.grasp import GraspEvent
from doffsim.stance import Stance

#: Factor from each accepted angle unit to radians.
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}
#: Factor from each accepted length unit to metres.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
#: Largest CSV file read [bytes]: 200 MB, hours of 100 Hz motion capture.
MAX_CSV_BYTES = 200_000_000
#: Pose columns of a part, ``<part>.<suffix>``: position then quaternion (w, x, y, z).
POSE_SUFFIXES = ("x", "y", "z", "qw", "qx", "qy", "qz")
#: Largest accepted ``| ‖q‖ − 1 |`` of a recorded quaternion: exporters that
#: round to 4 decimals stay within 1e-3; a norm off by more than 1 % is not a
#: rotation that lost precision but a broken or mislabelled column.
QUATERNION_NORM_TOLERANCE = 0.01
#: Joints that are lengths (root slides), in ``length_unit``; every other joint is an angle.
LENGTH_JOINTS = ("root_x", "root_y", "root_z")
EVENT_COLUMNS = GraspEvent._fields


def import_csv(
    path: str | os.PathLike[str],
    task: str,
    subject: Subject | str,
    stance: Stance | str | tuple[float, float, float],
    angle_unit: str = "rad",
    length_unit: str = "m",
    events_path: str | os.PathLike[str] | None = None,
) -> Demonstration:
    """Imports a recorded demonstration from CSV (layout in the module docstring).

    The frames file has a ``time`` column [s], one column per recorded joint
    (named as in ``JOINTS``; angles in ``angle_unit``, root slides in
    ``length_unit``) and seven columns ``<part>.x/.y/.z/.qw/.qx/.qy/.qz`` per
    PPE part (position in ``length_unit``, quaternion w, x, y, z,
    normalised). The optional events file has the columns
    ``time,grasper,site,part,action``.

    Args:
        path: The frames file.
        task: The PPE item (one of ``doffsim.ppe.PPE_ITEMS``).
        subject: Who was recorded: a Subject, or a name for
            :func:`~doffsim.demo.subjects.subject_from_name` (``"p50-female"``).
        stance: Where they stood, a Stance or ``"x,y,theta"`` [m, m, rad].
        angle_unit: ``"rad"`` or ``"deg"``.
        length_unit: ``"m"`` or ``"mm"``.
        events_path: The grasp events file, if any.

    Returns:
        The demonstration, ``source="recorded"``, joints in ``JOINTS`` order,
        parts in column order, no PPE state.

    Raises:
        InvalidValueError: For a unit, a file that cannot be read, a missing
            ``time`` column, unknown or duplicate columns (listing the valid
            names), an incomplete part pose group, a non-numeric or
            non-finite cell (naming row and column), a quaternion far from
            unit norm, unsorted times, bad grasp events, or anything the
            :class:`~doffsim.demo.types.Demonstration` rejects.
    """
    if not isinstance(angle_unit, str) or angle_unit not in ANGLE_UNITS:
        raise InvalidValueError(
            f"angle_unit {angle_unit!r} is not valid. Valid: {', '.join(ANGLE_UNITS)}"
        )
    if not isinstance(length_unit, str) or length_unit not in LENGTH_UNITS:
        raise InvalidValueError(
            f"length_unit {length_unit!r} is not valid. Valid: {', '.join(LENGTH_UNITS)}"
        )
    if isinstance(subject, str):
        subject = subject_from_name(subject)
    path = check_path(path)
    if events_path is not None:
        events_path = check_path(events_path)
    where = f"CSV file {path}"
    header, rows = _read_csv(path)
    joints, parts = _columns(where, header)
    values = _numbers(where, header, rows)
    times = values[:, header.index("time")]
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            raise InvalidValueError(
                f"{where}: time must be strictly increasing; row {rows[i][0]} (time "
                f"{float(times[i])!r}) is not after row {rows[i - 1][0]} "
                f"(time {float(times[i - 1])!r})"
            )
    angle, length = ANGLE_UNITS[angle_unit], LENGTH_UNITS[length_unit]
    qpos = np.empty((len(rows), len(joints)))
    for j, joint in enumerate(joints):
        qpos[:, j] = values[:, header.index(joint)] * (length if joint in LENGTH_JOINTS else angle)
    poses = np.zeros((len(rows), len(parts), 4, 4))
    poses[:, :, 3, 3] = 1.0
    for k, part in enumerate(parts):
        cols = [header.index(f"{part}.{s}") for s in POSE_SUFFIXES]
        poses[:, k, :3, 3] = values[:, cols[:3]] * length
        poses[:, k, :3, :3] = _rotations(where, part, values[:, cols[3:]], rows)
    events = _read_events(Path(events_path)) if events_path is not None else ()
    try:
        return Demonstration(
            task=task,
            subject=subject,
            stance=Stance.parse(stance),
            times=times,
            joint_names=joints,
            human_qpos=qpos,
            part_names=parts,
            part_poses=poses,
            grasp_events=events,
            source="recorded",
        )
    except DoffsimError as exc:
        if events_path is not None:
            where = f"CSV files {path} and {events_path}"
        raise InvalidValueError(f"{where}: {exc}") from exc


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (w, x, y, z), (..., 4) -> (..., 3, 3)."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _read_csv(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """The header and the data rows (with their 1-based line numbers) of a CSV file."""
    where = f"CSV file {path}"
    if not is_regular_file(path, where):
        raise InvalidValueError(f"cannot read {where}: it does not exist or is not a regular file")
    if path.stat().st_size > MAX_CSV_BYTES:
        raise InvalidValueError(f"{where} holds {path.stat().st_size} bytes; at most "
                                f"{MAX_CSV_BYTES} are read (hours of motion capture)")
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            lines = list(enumerate(csv.reader(f), start=1))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InvalidValueError(f"cannot read {where}: {exc}") from exc
    rows = [
        (n, [cell.strip() for cell in row])
        for n, row in lines
        if any(cell.strip() for cell in row) and not row[0].lstrip().startswith("#")
    ]
    if not rows:
        raise InvalidValueError(f"{where} is empty: it needs a header row and frame rows")
    (_, header), data = rows[0], rows[1:]
    for n, row in data:
        if len(row) != len(header):
            raise InvalidValueError(
                f"{where}: row {n} has {len(row)} cells; the header has {len(header)} columns"
            )
    return header, data


def _columns(where: str, header: list[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The joints (in ``JOINTS`` order) and parts (in column order) of a frames header."""
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise InvalidValueError(f"{where}: column {name!r} appears more than once")
        seen.add(name)
    if "time" not in seen:
        raise InvalidValueError(
            f"{where} has no 'time' column [s]; its columns are {', '.join(map(repr, header))}"
        )
    parts: dict[str, set[str]] = {}
    unknown = []
    for name in header:
        if name == "time" or name in JOINTS:
            continue
        part, dot, suffix = name.rpartition(".")
        if dot and part and suffix in POSE_SUFFIXES:
            parts.setdefault(part, set()).add(suffix)
        else:
            unknown.append(name)
    if unknown:
        raise InvalidValueError(
            f"{where}: unknown columns {', '.join(repr(u) for u in unknown)}. Valid columns: "
            f"'time', the joint names {', '.join(JOINTS)}, and per PPE part "
            f"{', '.join('<part>.' + s for s in POSE_SUFFIXES)}"
        )
    for part, suffixes in parts.items():
        missing = [f"{part}.{s}" for s in POSE_SUFFIXES if s not in suffixes]
        if missing:
            raise InvalidValueError(
                f"{where}: the pose of part {part!r} is incomplete; missing columns "
                f"{', '.join(missing)} (each part needs {', '.join(POSE_SUFFIXES)})"
            )
    joints = tuple(j for j in JOINTS if j in seen)
    return joints, tuple(parts)


def _numbers(where: str, header: list[str], rows: list[tuple[int, list[str]]]) -> np.ndarray:
    """The cells as floats, (rows, columns); non-numeric or non-finite cells raise."""
    out = np.empty((len(rows), len(header)))
    for i, (n, row) in enumerate(rows):
        for j, cell in enumerate(row):
            try:  # ASCII only: float() also reads other scripts' digits
                value = float(cell) if cell.isascii() else math.nan
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InvalidValueError(
                    f"{where}: row {n}, column {header[j]!r}: {cell!r} is not a finite number"
                )
            out[i, j] = value
    return out


def _rotations(
    where: str, part: str, q: np.ndarray, rows: list[tuple[int, list[str]]]
) -> np.ndarray:
    """Rotation matrices of the recorded quaternions of one part, (n, 3, 3)."""
    with np.errstate(over="ignore"):  # huge entries: infinite norm, rejected
        norms = np.linalg.norm(q, axis=-1)
    bad = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidValueError(
            f"{where}: row {rows[i][0]}: the quaternion of part {part!r} (qw, qx, qy, qz) = "
            f"{q[i].tolist()} has norm {norms[i]:.6g}; a rotation needs norm 1 (accepted "
            f"within {QUATERNION_NORM_TOLERANCE})"
        )
    return quaternion_to_matrix(q / norms[:, None])


def _read_events(path: Path) -> tuple[GraspEvent, ...]:
    """The grasp events of an events file (checked further by the Demonstration)."""
    where = f"CSV file {path}"
    header, rows = _read_csv(path)
    if sorted(header) != sorted(EVENT_COLUMNS):
        raise InvalidValueError(
            f"{where}: grasp event columns must be {', '.join(EVENT_COLUMNS)}; got "
            f"{', '.join(map(repr, header))}"
        )
    column = {name: header.index(name) for name in EVENT_COLUMNS}
    events = []
    for n, row in rows:
        cell = row[column["time"]]
        try:
            time = float(cell) if cell.isascii() else math.nan
        except ValueError:
            time = math.nan
        if not math.isfinite(time):
            raise InvalidValueError(
                f"{where}: row {n}, column 'time': {cell!r} is not a finite number"
            )
        events.append(GraspEvent(time, *(row[column[name]] for name in EVENT_COLUMNS[1:])))
    return tuple(events)
