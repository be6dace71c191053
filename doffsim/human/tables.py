"""Reads the human tables of ``models/human/`` (joint ranges, face, inertia)."""

from __future__ import annotations

import csv
import functools
import math
from typing import NamedTuple

from doffsim.human import names
from doffsim.paths import models_dir

#: Root joint ranges [m, rad]: room to step around the stance and to squat.
ROOT_RANGES = {
    "root_x": (-0.5, 0.5),
    "root_y": (-0.5, 0.5),
    "root_z": (-0.6, 0.1),
    "root_yaw": (-math.pi, math.pi),
}


class JointRange(NamedTuple):
    """Range of motion of one joint kind.

    Attributes:
        lower: Lower limit [rad].
        upper: Upper limit [rad].
        source: Where the numbers come from.
        status: How sure they are (read, secondary, UNVERIFIED...).
    """

    lower: float
    upper: float
    source: str
    status: str


class SegmentInertia(NamedTuple):
    """de Leva (1996) parameters of one segment, as fractions.

    Attributes:
        mass_fraction: Segment mass / body mass.
        com_fraction: Centre of mass from the segment's origin / length.
        rg_sagittal: Radius of gyration about the antero-posterior axis / length.
        rg_transverse: Radius of gyration about the medio-lateral axis / length.
        rg_longitudinal: Radius of gyration about the long axis / length.
    """

    mass_fraction: float
    com_fraction: float
    rg_sagittal: float
    rg_transverse: float
    rg_longitudinal: float


def _rows(name: str) -> list[dict[str, str]]:
    with open(models_dir() / "human" / name, newline="") as f:
        return list(csv.DictReader(f))


@functools.cache
def joint_ranges() -> dict[str, JointRange]:
    """Joint kind (``"elbow_flexion"``) -> range of motion [rad]."""
    return {
        row["joint"]: JointRange(
            math.radians(float(row["min_deg"])),
            math.radians(float(row["max_deg"])),
            row["source"],
            row["status"],
        )
        for row in _rows("joint_ranges.csv")
    }


@functools.cache
def face_landmarks(sex_code: str) -> dict[str, tuple[float, float, float]]:
    """Face template of one sex: name -> (x rel. sellion, y, z rel. vertex) [m]."""
    return {
        row["name"]: (
            float(row["x_rel_sellion_mm"]) / 1000.0,
            float(row["y_mm"]) / 1000.0,
            float(row["z_rel_vertex_mm"]) / 1000.0,
        )
        for row in _rows("face_landmarks.csv")
        if row["sex"] == sex_code
    }


@functools.cache
def segment_inertia(sex_code: str) -> dict[str, SegmentInertia]:
    """De Leva segment parameters of one sex: segment -> fractions."""
    return {
        row["segment"]: SegmentInertia(*(float(row[k]) for k in SegmentInertia._fields))
        for row in _rows("segment_inertia.csv")
        if row["sex"] == sex_code
    }


@functools.cache
def joint_limits() -> dict[str, tuple[float, float]]:
    """Every joint of the human model (``names.JOINTS``) -> its (lower, upper) range [rad; m].

    The model's own ranges: :data:`ROOT_RANGES` for the root, joint_ranges.csv
    for the others.
    """
    ranges = joint_ranges()
    return {joint: ROOT_RANGES[joint] if joint in ROOT_RANGES
            else (ranges[names.joint_kind(joint)].lower, ranges[names.joint_kind(joint)].upper)
            for joint in names.JOINTS}
