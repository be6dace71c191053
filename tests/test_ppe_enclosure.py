"""Whether an item surrounds the head or trunk: band cuts of polyhedra, and worn items."""

import math

import mujoco
import numpy as np
import pytest

from doffsim.ppe.enclosure import (
    _BOX_CORNERS,
    _BOX_EDGES,
    BodyEnclosure,
    band_outline,
    outline_contains_origin,
)
from doffsim.scene.build import build_scene


def _box(centre, half):
    return np.asarray(centre, float) + _BOX_CORNERS * np.asarray(half, float), _BOX_EDGES


def test_box_edges_are_the_twelve_unit_edges():
    assert len(_BOX_EDGES) == 12
    a, b = _BOX_CORNERS[_BOX_EDGES[:, 0]], _BOX_CORNERS[_BOX_EDGES[:, 1]]
    lengths = np.linalg.norm(a - b, axis=1)
    assert np.allclose(lengths, 2.0)


def test_band_cut_of_a_box_is_its_cross_section():
    # A box 2 x 1 x 4 around the origin cut by the band -0.5 <= z <= 0: no
    # vertex lies in the band, so the cut is the edges' crossings of both
    # planes, the rectangle |x| <= 1, |y| <= 0.5 (to 1e-12).
    points, edges = _box((0, 0, 0), (1.0, 0.5, 2.0))
    xy = band_outline(points, edges, -0.5, 0.0)
    assert len(xy) == 8
    assert np.allclose(np.sort(np.abs(xy[:, 0])), 1.0, atol=1e-12)
    assert np.allclose(np.abs(xy[:, 1]), 0.5, atol=1e-12)
    assert outline_contains_origin(xy)


def test_a_box_beside_below_or_above_the_axis_does_not_surround_it():
    for centre in ((1.5, 0.0, 0.0), (0.0, 0.0, -3.0), (0.0, 0.0, 2.5)):
        points, edges = _box(centre, (1.0, 0.5, 2.0))
        xy = band_outline(points, edges, -0.5, 0.0)
        assert not outline_contains_origin(xy), centre
    # A box reaching into the band from below only just: cut, around the axis.
    points, edges = _box((0.0, 0.0, -2.4), (1.0, 0.5, 2.0))
    assert outline_contains_origin(band_outline(points, edges, -0.5, 0.0))


def test_a_tilted_box_is_cut_where_it_crosses_the_band():
    # A slab 0.2 thick about the line x = z (45 deg), |y| <= 1: |x - z| <=
    # 0.1 / cos 45. Its cut by -0.5 <= z <= 0 spans x in [-0.641, 0.141]:
    # around the origin; shifted +0.2 in x, [-0.441, 0.341]; +0.7, [0.059, 0.841]: not.
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    local = _BOX_CORNERS * np.array([0.1 / c, 1.0, 3.0]) @ np.diag([c, 1, 1])
    for shift, inside in ((0.0, True), (0.2, True), (0.7, False)):
        points = local @ R.T + [shift, 0, 0]
        assert outline_contains_origin(band_outline(points, _BOX_EDGES, -0.5, 0.0)) == inside


def test_degenerate_outlines_enclose_nothing():
    assert not outline_contains_origin(np.zeros((0, 2)))
    assert not outline_contains_origin(np.array([[-1.0, 0.0], [1.0, 0.0]]))
    assert not outline_contains_origin(np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]]))
    assert outline_contains_origin(np.array([[-1.0, -1.0], [1.0, -1.0], [0.0, 1.0]]))


@pytest.fixture(scope="module")
def goggles():
    model, handle = build_scene("p50-male", (0.8, 0.0, math.pi), ppe="goggles")
    return model, handle


def test_worn_goggles_surround_the_head_not_the_trunk_and_clear_when_lifted(goggles):
    model, handle = goggles
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_forward(model, data)
    enclosure = BodyEnclosure(model, int(handle.ppe_item.bodies[0]))
    assert enclosure.parts == ("head", "torso")
    assert enclosure.surrounded(data) == {"head"}
    free = handle.ppe_item.free_qpos
    # Raised 0.3 m above the crown: clear. Moved 0.4 m forward: in front only.
    for axis, shift in ((2, 0.3), (0, 0.4), (1, 0.4)):
        handle.reset(model, data)
        data.qpos[free + axis] += shift
        mujoco.mj_forward(model, data)
        assert enclosure.surrounded(data) == frozenset(), (axis, shift)
