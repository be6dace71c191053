"""The carried item's clearance from the person and the departure that keeps it."""

import mujoco
import numpy as np
import pytest

from doffsim import geometry
from doffsim.demo.subjects import subject_from_name
from doffsim.errors import DoffsimError
from doffsim.pipelines.capsules import Capsules, nearest_capsule_distance
from doffsim.pipelines.departure import (
    ITEM_CLEARANCE,
    SLACK,
    HeldItem,
    clear_leg,
    geom_points,
    held_item,
    is_clear,
    item_clearance,
    moved_capsules,
    person_capsules,
)
from doffsim.scene.build import build_scene
from doffsim.stance import Stance


def _ball(radius=0.1, centre=(0.0, 0.0, 0.0)):
    c = np.array([centre], dtype=float)
    return Capsules(c, c.copy(), np.array([radius]), np.array([1]))


def _at(*xyz):
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _line(a, b, n=50):
    s = np.linspace(0.0, 1.0, n + 1)[1:]
    out = np.tile(np.eye(4), (n, 1, 1))
    out[:, :3, 3] = a[:3, 3] + s[:, None] * (b[:3, 3] - a[:3, 3])
    return out


def test_item_clearance_is_the_distance_between_surfaces():
    # A 1 cm ball held 5 cm ahead of the tool, a 10 cm ball of a person at the origin.
    item = HeldItem(np.array([[0.05, 0.0, 0.0]]), np.array([0.01]))
    tools = np.array([_at(0.08, 0.0, 0.0), _at(0.07, 0.0, 0.0), _at(1.0, 0.0, 0.0)])
    c = item_clearance(item, _ball(), tools)
    np.testing.assert_allclose(c[:2], [0.02, 0.01], atol=1e-12)  # [m]
    assert c[2] == np.inf  # beyond the clearance: not computed
    # The item turns with the tool: rotated 180 deg about z it points back, 6 cm in.
    T = _at(0.1, 0.0, 0.0)
    T[:3, :3] = np.diag([-1.0, -1.0, 1.0])
    assert item_clearance(item, _ball(), T[None])[0] == pytest.approx(-0.06, abs=1e-12)


def test_is_clear_allows_a_close_start_but_no_closer():
    c = ITEM_CLEARANCE
    assert is_clear([np.inf, c + 0.02, np.inf])
    assert not is_clear([np.inf, c - 0.01, np.inf])  # under the clearance on the way
    assert is_clear([c / 3, c / 3, c / 2, np.inf])  # starts close, moves off
    assert not is_clear([c / 3, c / 6, np.inf])  # starts close, comes closer
    assert is_clear([c / 3, c / 3 - 0.5 * SLACK, np.inf])  # within the slack


def test_clear_leg_keeps_a_clear_leg_and_lifts_one_that_sweeps_the_person():
    person = _ball(0.1)
    item = HeldItem(np.zeros((1, 3)), np.array([0.02]))

    def clearance(T):
        return item_clearance(item, person, T)

    start = _at(0.0, 0.0, 0.2)  # 8 cm over the person's top
    low_drop = _at(0.3, 0.0, -0.2)
    far_drop = _at(0.5, 0.0, 0.2)
    kept = clear_leg(start, np.array([1.0, 0.0, 0.0]), lambda T: _line(T, far_drop), _line,
                     clearance)
    assert kept.clear and kept.away == 0.0 and kept.up == 0.0
    np.testing.assert_array_equal(kept.via, start)
    # Straight down to the low drop the item would graze the person: the leg
    # backs away or rises first, and keeps the clearance all the way.
    moved = clear_leg(start, np.array([1.0, 0.0, 0.0]), lambda T: _line(T, low_drop), _line,
                      clearance)
    assert moved.clear and moved.away + moved.up > 0.0
    direct = clearance(np.concatenate([start[None], _line(start, low_drop)]))
    assert not is_clear(direct)
    path = np.concatenate([start[None], _line(start, moved.via), _line(moved.via, low_drop)])
    assert is_clear(clearance(path))
    np.testing.assert_allclose(moved.via[:3, 3] - start[:3, 3], [moved.away, 0.0, moved.up])
    # Unreachable departures are skipped.
    none = clear_leg(start, np.array([1.0, 0.0, 0.0]), lambda T: _line(T, low_drop), _line,
                     clearance, reachable=lambda T: False)
    assert not none.clear and none.away == 0.0 and none.up == 0.0
    assert none.clearance < ITEM_CLEARANCE


def test_geom_points_of_simple_shapes():
    model = mujoco.MjModel.from_xml_string("""
    <mujoco><worldbody>
      <geom name="s" type="sphere" size="0.05" pos="1 0 0"/>
      <geom name="c" type="capsule" size="0.02 0.1" pos="0 1 0"/>
      <geom name="b" type="box" size="0.1 0.2 0.3" pos="0 0 1"/>
    </worldbody></mujoco>""")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    points, radius = geom_points(model, data, [0, 1, 2], voxel=0.01)
    expected = {(1.0, 0.0, 0.0): 0.05, (0.0, 1.0, -0.1): 0.02, (0.0, 1.0, 0.0): 0.02,
                (0.0, 1.0, 0.1): 0.02, (0.0, 0.0, 1.0): float(np.linalg.norm([0.1, 0.2, 0.3]))}
    got = {tuple(np.round(p, 9) + 0.0): r for p, r in zip(points, radius, strict=True)}
    assert got.keys() == expected.keys()
    for key, r in expected.items():
        assert got[key] == pytest.approx(r, abs=1e-9)


@pytest.fixture(scope="module")
def hooded():
    """A worn hood held at its left fringe: the item, the person and the tool pose."""
    model, handle = build_scene(subject_from_name("p50-female").anthropometry,
                                Stance(1.0, 0.0, np.pi), ppe="hood")
    data = mujoco.MjData(model)
    handle.reset(model, data)
    mujoco.mj_forward(model, data)
    site = handle.ppe_item.grasp_sites["fringe_left"]
    T_tool = geometry.from_pos_mat(data.site_xpos[site], data.site_xmat[site])
    item = held_item(*geom_points(model, data, handle.ppe_item.geoms), T_tool)
    return item, person_capsules(model, data), T_tool


def test_a_worn_hood_touches_the_person_and_clears_them_lifted_off(hooded):
    item, person, T_tool = hooded
    worn = item_clearance(item, person, T_tool[None])[0]
    assert worn < 0.0  # pads on the head, the cape on the shoulders (capsules contain geoms)
    lifted = T_tool.copy()
    lifted[2, 3] += 0.6  # [m] over the head
    assert item_clearance(item, person, lifted[None])[0] == np.inf
    # The same person moved with the scene's stance moves their capsules.
    shifted = moved_capsules(person, _at(0.0, 0.0, 0.6))
    assert item_clearance(item, shifted, lifted[None])[0] == pytest.approx(worn, abs=1e-12)


def test_item_clearance_equals_the_brute_force_distance(hooded):
    # The bounding-sphere shortcut must give exactly the per-point answer:
    # the hood held at random poses around the head, from touching to far.
    item, person, T_tool = hooded
    rng = np.random.default_rng(0)
    poses = np.tile(T_tool, (200, 1, 1))
    poses[:, :3, 3] += rng.uniform(-0.4, 0.4, (200, 3))  # [m]
    got = item_clearance(item, person, poses)
    points = np.einsum("kij,pj->kpi", poses[:, :3, :3], item.points) + poses[:, None, :3, 3]
    brute = nearest_capsule_distance(points.reshape(-1, 3), person).reshape(points.shape[:2])
    brute = (brute - item.radius).min(axis=1)
    # At the clearance and beyond, either answer may read +inf.
    brute[brute >= ITEM_CLEARANCE] = np.inf
    got[got >= ITEM_CLEARANCE] = np.inf
    finite = np.isfinite(got)
    assert 20 < finite.sum() < 190  # both kinds of pose are in the sample
    np.testing.assert_array_equal(np.isfinite(brute), finite)
    np.testing.assert_allclose(got[finite], brute[finite], atol=1e-12)  # [m]


def test_clear_leg_without_a_clear_way_takes_the_least_close_reachable_one():
    # No departure keeps clear; the higher the leg goes the less close it
    # comes, and the robot reaches 0.1 m up at most: the least close of the
    # reachable ones (the first of the ties, the shortest) wins.
    z0 = 0.2
    start = _at(0.0, 0.0, z0)

    def clearance(T):  # [m]: 0.01 + 0.05 per metre risen, under ITEM_CLEARANCE
        out = np.full(T.shape[0], 0.01 + 0.05 * (T[:, 2, 3].max() - z0))
        out[0] = np.inf
        return out

    asked = []

    def reachable(T):
        asked.append(T[2, 3] - z0)
        return T[2, 3] - z0 <= 0.1 + 1e-9

    way = clear_leg(start, np.array([1.0, 0.0, 0.0]), lambda T: _line(T, _at(0.5, 0.0, z0)),
                    _line, clearance, reachable)
    assert not way.clear
    assert (way.away, way.up) == (0.0, 0.1)
    assert way.clearance == pytest.approx(0.015, abs=1e-12)  # [m]
    assert max(asked) == pytest.approx(0.3)  # the higher ones were asked, and refused


@pytest.mark.parametrize("geoms, voxel", [([], 0.02), ([5], 0.02), ([-1], 0.02),
                                          ([0], 0.0), ([0], float("nan"))])
def test_geom_points_rejects_bad_input(geoms, voxel):
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="sphere" size="0.05"/></worldbody></mujoco>')
    data = mujoco.MjData(model)
    with pytest.raises(DoffsimError, match=r"geoms|voxel"):
        geom_points(model, data, geoms, voxel=voxel)


def test_clearance_and_departures_reject_bad_input():
    item = HeldItem(np.zeros((1, 3)), np.array([0.01]))
    with pytest.raises(DoffsimError, match="tool poses"):
        item_clearance(item, _ball(), np.eye(4))  # one pose without its batch axis
    with pytest.raises(DoffsimError, match="tool poses"):
        item_clearance(item, _ball(), np.full((2, 4, 4), np.nan))
    start = _at(0.0, 0.0, 0.5)
    for bad in ({"away": ()}, {"up": (0.0, -0.1)}):
        with pytest.raises(DoffsimError, match=r"away|up"):
            clear_leg(start, np.array([1.0, 0.0, 0.0]), lambda T: T[None], _line,
                      lambda T: item_clearance(item, _ball(), T), **bad)
