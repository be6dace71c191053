"""Stance search (eq. 5.10): targets, reachability map, map-pruned vs brute-force search."""

import math
import os

import mujoco
import numpy as np
import pytest

from doffsim import geometry
from doffsim.demo.generate import generate_demonstration
from doffsim.demo.types import Subject
from doffsim.errors import InvalidValueError, UnknownNameError
from doffsim.human.anthropometry import Anthropometry
from doffsim.ik import stance_targets
from doffsim.ik.arm import ArmIK
from doffsim.ik.closest_fit import closest_fit
from doffsim.ik.reachability import (
    ReachabilitySettings,
    arm_kinematics,
    build_reachability_map,
    robot_kinematics,
)
from doffsim.ik.stance_grid import StanceGrid, default_grid
from doffsim.ik.stance_search import (
    BATCH_MIN_STANCES,
    CLOSEST_FIT,
    FEASIBLE,
    UNREACHABLE,
    search_stances,
    search_stances_brute_force,
)
from doffsim.ik.stance_targets import resample_waypoints, transfer_targets, world_targets
from doffsim.process.processed import process_demonstration
from doffsim.robot import names
from doffsim.scene.build import build_scene
from doffsim.scene.tasks import ROBOT_GRASP_SITES, TASK_TOOLS
from doffsim.stance import DEMO_STANCE, Stance, stance_to_world
from doffsim.viz.plots import plot_stance_grid

SUBJECT = Subject("p50-female", Anthropometry.from_percentile(50, "female"))
GOGGLES_TOOLS = TASK_TOOLS["goggles"]
TWO_GRIPPERS = {"left": "gripper", "right": "gripper"}
#: A coarse map that builds in about a second per arm; coarser is looser,
#: hence at least as conservative as the default map.
TEST_SETTINGS = ReachabilitySettings(voxel=0.06, directions=60, samples=300_000, dilation=1)
#: The synthetic two-arm task is made at this stance.
S0 = Stance(0.9, 0.0, math.pi)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    old = os.environ.get("DOFFSIM_CACHE")
    path = tmp_path_factory.mktemp("cache")
    os.environ["DOFFSIM_CACHE"] = str(path)
    yield path
    if old is None:
        del os.environ["DOFFSIM_CACHE"]
    else:
        os.environ["DOFFSIM_CACHE"] = old


@pytest.fixture(scope="module")
def goggles_map(cache):
    return build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS)


@pytest.fixture(scope="module")
def grippers_map(cache):
    return build_reachability_map(TWO_GRIPPERS, TEST_SETTINGS)


@pytest.fixture(scope="module")
def goggles_ik():
    return ArmIK(GOGGLES_TOOLS)


@pytest.fixture(scope="module")
def grippers_ik():
    return ArmIK(TWO_GRIPPERS)


@pytest.fixture(scope="module")
def goggles():
    demo = generate_demonstration("goggles", SUBJECT)
    (processed,) = process_demonstration(demo)
    model, handle = build_scene(SUBJECT.anthropometry, DEMO_STANCE, ppe="goggles")
    return demo, processed, model, handle


@pytest.fixture(scope="module")
def goggles_targets(goggles):
    demo, processed, model, handle = goggles
    return transfer_targets(processed, model, handle, demo=demo)


def _small_grid(xs=(0.75, 0.9, 1.05, 1.2), ys=(-0.2, 0.0, 0.2), thetas=(-0.3, 0.0, 0.3)):
    return StanceGrid(np.array(xs), np.array(ys), math.pi + np.array(thetas))


# --------------------------------------------------------------------------
# Synthetic two-arm task: targets from FK of known joint trajectories at S0.


def _synthetic_q(arm, n=8):
    """A smooth joint trajectory near home (both arms bent forward), (n, 7)."""
    sign = 1.0 if arm == "left" else -1.0
    s = np.linspace(0.0, 1.0, n)[:, None]
    start = np.array([sign * 0.35, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0])
    delta = np.array([sign * 0.15, -0.15, sign * 0.1, -0.2, 0.1, 0.15, 0.2])
    return start + s * delta


def _synthetic_targets(kinematics, arms=names.ARMS, n=8):
    T_stance_world = geometry.inverse(stance_to_world(S0))
    return {arm: T_stance_world @ kinematics[arm].fk(_synthetic_q(arm, n)) for arm in arms}


@pytest.fixture(scope="module")
def grippers_kin():
    return robot_kinematics(TWO_GRIPPERS)


def _synthetic_grid():
    # S0, two neighbours, and S0 shifted 2 m forward (out of reach).
    return StanceGrid(np.array([0.9, 1.0, 2.9]), np.array([0.0, 0.1]), np.array([math.pi]))


# --------------------------------------------------------------------------
# Kinematics and the map.


@pytest.mark.parametrize("tools", [GOGGLES_TOOLS, TWO_GRIPPERS])
def test_vectorised_fk_and_jacobian_match_mujoco(tools):
    ik = ArmIK(tools)
    data = mujoco.MjData(ik.model)
    rng = np.random.default_rng(3)
    for arm in names.ARMS:
        kin = arm_kinematics(ik.model, arm, ik.tools[arm])
        q = kin.limits[:, 0] + (kin.limits[:, 1] - kin.limits[:, 0]) * rng.random((10, 7))
        T, J = kin.fk_jacobian(q)
        joints = [ik.model.joint(n).id for n in names.arm_joints(arm)]
        site = ik.model.site(names.tool_site(arm)).id
        for i in range(len(q)):
            np.testing.assert_allclose(T[i], ik.tool_pose(arm, q[i]), atol=1e-9)
            data.qpos[:] = ik.home
            data.qpos[ik.model.jnt_qposadr[joints]] = q[i]
            mujoco.mj_kinematics(ik.model, data)
            mujoco.mj_comPos(ik.model, data)
            jp, jr = np.zeros((3, ik.model.nv)), np.zeros((3, ik.model.nv))
            mujoco.mj_jacSite(ik.model, data, jp, jr, site)
            dofs = ik.model.jnt_dofadr[joints]
            np.testing.assert_allclose(J[i], np.vstack([jp, jr])[:, dofs], atol=1e-9)


def test_map_accepts_fresh_reachable_poses(goggles_map, grippers_map):
    """Conservative: poses FK'd from new joint samples (another seed) are all in the map."""
    for reach_map, tools in ((goggles_map, GOGGLES_TOOLS), (grippers_map, TWO_GRIPPERS)):
        kinematics = robot_kinematics(tools)
        rng = np.random.default_rng(99)
        for arm in names.ARMS:
            kin = kinematics[arm]
            q = kin.limits[:, 0] + (kin.limits[:, 1] - kin.limits[:, 0]) * rng.random((20_000, 7))
            assert reach_map.reachable(arm, kin.fk(q)).mean() >= 0.999


def test_map_rejects_far_poses(goggles_map):
    T = np.tile(np.eye(4), (3, 1, 1))
    T[:, :3, 3] = [[3.0, 0.0, 1.0], [0.0, 0.0, 4.0], [-2.5, 1.0, 0.5]]
    assert not goggles_map.reachable("right", T).any()
    assert goggles_map.reachable("right", T[0]).shape == ()


def test_undilated_map_is_a_subset(cache):
    tight = build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS._replace(dilation=0), ("right",))
    loose = build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS, ("right",))
    kin = robot_kinematics(GOGGLES_TOOLS)["right"]
    q = kin.limits[:, 0] + (kin.limits[:, 1] - kin.limits[:, 0]) * np.random.default_rng(5).random(
        (5000, 7)
    )
    T = kin.fk(q)
    T[::2, :3, 3] += np.random.default_rng(6).normal(scale=0.3, size=(2500, 3))
    a, b = tight.reachable("right", T), loose.reachable("right", T)
    assert not (a & ~b).any() and b.sum() > a.sum()


def test_map_cache_is_reused_and_written_atomically(cache, goggles_map):
    files = sorted((cache / "reachability").glob("*.npz"))
    assert len(files) >= 2 and not list((cache / "reachability").glob("*.tmp"))
    again = build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS)
    for arm in names.ARMS:
        np.testing.assert_array_equal(again.arms[arm].occupancy, goggles_map.arms[arm].occupancy)
    # A damaged file is rebuilt, not trusted.
    right = next(f for f in files if f.name.startswith("right-suction"))
    right.write_bytes(b"not a map")
    rebuilt = build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS, ("right",))
    np.testing.assert_array_equal(
        rebuilt.arms["right"].occupancy, goggles_map.arms["right"].occupancy
    )


def test_settings_and_map_inputs_are_checked(goggles_map):
    with pytest.raises(InvalidValueError):
        build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS._replace(voxel=0.0))
    with pytest.raises(InvalidValueError):
        build_reachability_map(GOGGLES_TOOLS, TEST_SETTINGS._replace(dilation=-1))
    with pytest.raises(UnknownNameError):
        goggles_map.reachable("middle", np.eye(4))
    with pytest.raises(InvalidValueError):
        goggles_map.reachable("right", np.full((4, 4), np.nan))


# --------------------------------------------------------------------------
# Targets and grid.


def test_goggles_targets_hold_the_frame_front_site(goggles, goggles_targets):
    demo, processed, model, handle = goggles
    assert set(goggles_targets) == {"right"}
    T = goggles_targets["right"]
    assert T.shape == (processed.segment.n_frames, 4, 4) and not T.flags.writeable
    # Frame 0: T_transfer,0 is the part's own pose, so the target is the site's world pose.
    site = handle.ppe_item.grasp_sites["frame_front"]
    data = mujoco.MjData(model)
    start = processed.segment.start_index
    root = demo.part_names.index("goggles")
    T_site = np.eye(4)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.site_quat[site])
    T_site[:3, :3], T_site[:3, 3] = R.reshape(3, 3), model.site_pos[site]
    expected = demo.part_poses[start, root] @ T_site
    np.testing.assert_allclose(stance_to_world(DEMO_STANCE) @ T[0], expected, atol=1e-9)
    # The approach axis points into the lens, back toward the face (-x of the stance frame).
    assert T[0, 0, 2] < -0.8
    # Without the demonstration the frame's offset from the band comes from the worn item.
    home = transfer_targets(processed, model, handle)["right"]
    np.testing.assert_allclose(home[0], T[0], atol=0.02)
    del data


def test_transfer_targets_reject_bad_requests(goggles, monkeypatch):
    _demo, processed, model, handle = goggles
    with pytest.raises(UnknownNameError, match="left"):
        transfer_targets(processed, model, handle, arms=("left",))
    with pytest.raises(UnknownNameError):
        transfer_targets(processed, model, handle, arms=("middle",))
    monkeypatch.setattr(stance_targets, "ROBOT_GRASP_SITES", {"goggles": {"right": "visor_lip"}})
    with pytest.raises(UnknownNameError, match="visor_lip"):
        transfer_targets(processed, model, handle)
    bare_model, bare_handle = build_scene(SUBJECT.anthropometry, DEMO_STANCE)
    with pytest.raises(InvalidValueError, match="no PPE item"):
        transfer_targets(processed, bare_model, bare_handle)


def test_grasp_site_table_names_every_item():
    assert set(ROBOT_GRASP_SITES) == set(TASK_TOOLS)
    for task, sites in ROBOT_GRASP_SITES.items():
        suction = [a for a, t in TASK_TOOLS[task].items() if t == "suction"]
        assert set(sites) == (set(suction) if suction else set(names.ARMS))


def test_default_grid_is_full_size_and_off_the_pedestal():
    grid = default_grid()
    assert len(grid) >= 1000 and grid.shape == (15, 13, 7)
    assert grid.stances[:, 0].min() > 0.6  # rows with the toes on the pedestal are gone
    assert np.allclose(np.unique(grid.stances[:, 2]), grid.thetas)
    assert not grid.stances.flags.writeable


def test_bad_grids_and_targets_raise(goggles_targets):
    with pytest.raises(InvalidValueError, match="empty"):
        StanceGrid(np.array([]), np.array([0.0]), np.array([math.pi]))
    with pytest.raises(InvalidValueError):
        StanceGrid(np.array([1.0, 0.9]), np.array([0.0]), np.array([math.pi]))
    with pytest.raises(InvalidValueError, match="pedestal"):
        StanceGrid(np.array([0.0]), np.array([0.0]), np.array([math.pi]))
    grid = _small_grid()
    bad = np.array(goggles_targets["right"][:5])
    bad[2, 0, 3] = np.nan
    with pytest.raises(InvalidValueError):
        search_stances({"right": bad}, grid, GOGGLES_TOOLS)
    with pytest.raises(UnknownNameError):
        search_stances({"middle": goggles_targets["right"]}, grid, GOGGLES_TOOLS)
    with pytest.raises(InvalidValueError):
        search_stances({}, grid, GOGGLES_TOOLS)
    sheared = np.array(goggles_targets["right"][:5])
    sheared[:, 0, 0] = 2.0
    with pytest.raises(InvalidValueError, match="rigid"):
        search_stances({"right": sheared}, grid, GOGGLES_TOOLS)
    with pytest.raises(InvalidValueError):
        search_stances(goggles_targets, "grid", GOGGLES_TOOLS)
    with pytest.raises(InvalidValueError):
        search_stances(goggles_targets, grid, GOGGLES_TOOLS, max_iterations=0)
    with pytest.raises(InvalidValueError, match="batched"):
        search_stances(goggles_targets, grid, GOGGLES_TOOLS, batched="yes")
    with pytest.raises(UnknownNameError):
        search_stances(goggles_targets, grid, {"right": "magnet"})
    with pytest.raises(InvalidValueError):
        resample_waypoints(goggles_targets, 1)


def test_world_targets_apply_the_stance_displacement(goggles_targets):
    grid = _small_grid()
    T = resample_waypoints(goggles_targets, 5)
    W = world_targets(T, grid)["right"]
    assert W.shape == (len(grid), 5, 4, 4)
    k = 7
    np.testing.assert_allclose(W[k, 3], stance_to_world(grid.stance(k)) @ T["right"][3])


# --------------------------------------------------------------------------
# Search.


def test_goggles_search_agrees_with_brute_force(goggles, goggles_targets, goggles_map, goggles_ik):
    _demo, processed, *_ = goggles
    # The removal phase (face to off the head): some stances reach it, some do not.
    removal = {"right": goggles_targets["right"][: processed.changepoint + 1]}
    targets = resample_waypoints(removal, 8)
    grid = _small_grid()
    budget = {"max_iterations": 150, "tracking_iterations": 50}  # the same oracle for both
    fast = search_stances(targets, grid, GOGGLES_TOOLS, goggles_map, ik=goggles_ik,
                          batched=True, **budget)
    slow = search_stances_brute_force(targets, grid, GOGGLES_TOOLS, ik=goggles_ik, **budget)
    # A small grid is searched one stance after the other: ArmIK's numbers exactly.
    auto = search_stances(targets, grid, GOGGLES_TOOLS, goggles_map, ik=goggles_ik, **budget)
    assert len(grid) < BATCH_MIN_STANCES
    for s in auto.indices(FEASIBLE):
        np.testing.assert_array_equal(auto.trajectories[s]["right"].q,
                                      slow.trajectories[s]["right"].q)
    assert FEASIBLE in set(slow.status) and UNREACHABLE in set(slow.status)
    assert (fast.status == slow.status).mean() >= 0.99
    assert fast.ik_iterations <= slow.ik_iterations
    # The same iterations (doffsim.ik.batch), the QPs solved apart: equal up to rounding.
    for s in fast.indices(FEASIBLE):
        np.testing.assert_allclose(
            fast.trajectories[s]["right"].q, slow.trajectories[s]["right"].q, rtol=0, atol=1e-8
        )
    assert fast.feasible == slow.feasible and fast.chosen == slow.chosen
    if fast.feasible:
        T = world_targets(targets, grid)["right"][fast.chosen]
        q = fast.trajectories[fast.chosen]["right"].q
        kin = robot_kinematics(GOGGLES_TOOLS)["right"]
        assert np.abs(kin.fk(q)[:, :3, 3] - T[:, :3, 3]).max() < 1e-3 + 1e-6


def test_full_goggles_transfer_is_pruned_by_the_map(goggles_targets, goggles_map, goggles_ik):
    targets = resample_waypoints(goggles_targets, 20)
    grid = _small_grid(xs=(0.8, 1.1), ys=(-0.2, 0.2), thetas=(0.0,))
    fast = search_stances(targets, grid, GOGGLES_TOOLS, goggles_map, ik=goggles_ik)
    slow = search_stances_brute_force(targets, grid, GOGGLES_TOOLS, ik=goggles_ik)
    np.testing.assert_array_equal(fast.status, slow.status)
    assert fast.ik_iterations < slow.ik_iterations


def test_synthetic_two_arm_task(grippers_kin, grippers_map, grippers_ik):
    targets = _synthetic_targets(grippers_kin)
    grid = _synthetic_grid()
    fast = search_stances(targets, grid, TWO_GRIPPERS, grippers_map, ik=grippers_ik)
    slow = search_stances_brute_force(targets, grid, TWO_GRIPPERS, ik=grippers_ik)
    s0 = next(i for i, s in enumerate(grid.stances) if np.allclose(s, S0))
    far = next(i for i, s in enumerate(grid.stances) if np.isclose(s[0], S0.x + 2.0))
    assert fast.status[s0] == FEASIBLE and fast.feasible
    assert fast.status[far] == UNREACHABLE and fast.pruned[far]
    assert fast.arms == ("left", "right") and set(fast.trajectories[s0]) == {"left", "right"}
    assert (fast.status == slow.status).mean() >= 0.99
    assert fast.position_error[s0] < 1e-3 and fast.rotation_error[s0] < 1e-2
    assert fast.chosen is not None and fast.status[fast.chosen] == FEASIBLE
    assert np.isfinite(fast.score[fast.chosen]) and fast.score[fast.chosen] > 0
    assert fast.ik_iterations < slow.ik_iterations


def _assert_batched_is_one_by_one(targets, grid, tools, reach_map, ik, **budget):
    """The batched search (doffsim.ik.batch) against the one-by-one one: the same search.

    Same statuses, solves, iterations and choice; joints within 1e-7 rad
    (rounding, amplified along a path; tests/test_ik_batch.py).
    """
    batched = search_stances(targets, grid, tools, reach_map, ik=ik, batched=True, **budget)
    single = search_stances(targets, grid, tools, reach_map, ik=ik, batched=False, **budget)
    np.testing.assert_array_equal(batched.status, single.status)
    assert (batched.ik_solves, batched.ik_iterations) == (single.ik_solves, single.ik_iterations)
    assert batched.chosen == single.chosen
    assert set(batched.trajectories) == set(single.trajectories)
    for s, arms in batched.trajectories.items():
        for arm, t in arms.items():
            np.testing.assert_allclose(t.q, single.trajectories[s][arm].q, rtol=0, atol=1e-7)
    return batched


def test_batched_two_arm_search_is_the_one_by_one_search(grippers_kin, grippers_map,
                                                          grippers_ik):
    targets = _synthetic_targets(grippers_kin)
    result = _assert_batched_is_one_by_one(targets, _synthetic_grid(), TWO_GRIPPERS,
                                           grippers_map, grippers_ik)
    assert result.feasible
    # Nothing feasible (one iteration per tracked waypoint is too few), though
    # the map lets stances through: the closest fits start from the tracked
    # first solves, which are not solved (or counted) again.
    result = _assert_batched_is_one_by_one(targets, _synthetic_grid(), TWO_GRIPPERS,
                                           grippers_map, grippers_ik, tracking_iterations=1)
    assert CLOSEST_FIT in set(result.status) and not result.pruned.all()


def test_closest_fit_when_nothing_is_feasible(grippers_kin, grippers_map, grippers_ik):
    targets = _synthetic_targets(grippers_kin)
    # Carry the middle waypoints of the left arm 1.5 m up: out of reach everywhere.
    left = np.array(targets["left"])
    left[3:5, 2, 3] += 1.5
    targets = {"left": left, "right": targets["right"]}
    grid = _synthetic_grid()
    fast = search_stances(targets, grid, TWO_GRIPPERS, grippers_map, ik=grippers_ik)
    slow = search_stances_brute_force(targets, grid, TWO_GRIPPERS, ik=grippers_ik)
    s0 = next(i for i, s in enumerate(grid.stances) if np.allclose(s, S0))
    assert not fast.feasible and FEASIBLE not in set(fast.status)
    assert fast.status[s0] == CLOSEST_FIT
    np.testing.assert_array_equal(fast.status, slow.status)
    fit = fast.trajectories[s0]
    assert fit["left"].q.shape == (8, 7) and fit["right"].q.shape == (8, 7)
    assert fit["left"].position_error[3:5].min() > 0.5  # cannot follow the raised waypoints
    assert fit["left"].position_error[[0, -1]].max() < 2e-3  # but starts and ends on the path
    assert fast.position_error[s0] > 0.5
    assert fast.chosen is not None and fast.status[fast.chosen] == CLOSEST_FIT
    limits = grippers_kin["left"].limits
    assert (fit["left"].q >= limits[:, 0] - 1e-12).all()
    assert (fit["left"].q <= limits[:, 1] + 1e-12).all()
    # Without closest fits everything is unreachable.
    none = search_stances(
        targets, grid, TWO_GRIPPERS, grippers_map, ik=grippers_ik, closest_fits=False
    )
    assert set(none.status) == {UNREACHABLE} and none.chosen is None


def test_closest_fit_follows_reachable_paths(grippers_kin):
    kin = grippers_kin["right"]
    q = _synthetic_q("right", 6)
    T = kin.fk(q)[None]
    fit = closest_fit(kin, T, q[0][None] + 0.05)
    assert fit.position_error.max() < 1e-3 and fit.rotation_error.max() < 1e-2


def test_search_is_deterministic(grippers_kin, grippers_map, grippers_ik):
    targets = _synthetic_targets(grippers_kin)
    grid = _synthetic_grid()
    a = search_stances(targets, grid, TWO_GRIPPERS, grippers_map, ik=grippers_ik)
    b = search_stances(targets, grid, TWO_GRIPPERS, grippers_map, ik=ArmIK(TWO_GRIPPERS))
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.position_error, b.position_error)
    assert a.chosen == b.chosen and a.ik_iterations == b.ik_iterations
    for s, per_arm in a.trajectories.items():
        for arm, traj in per_arm.items():
            np.testing.assert_array_equal(traj.q, b.trajectories[s][arm].q)


def test_extra_seeds_only_add_feasible_stances(goggles, goggles_targets, goggles_map, goggles_ik):
    _demo, processed, *_ = goggles
    removal = {"right": goggles_targets["right"][: processed.changepoint + 1]}
    targets = resample_waypoints(removal, 8)
    grid = _small_grid(xs=(0.75, 0.9), ys=(-0.2, 0.2), thetas=(-0.3, 0.3))
    home = search_stances(targets, grid, GOGGLES_TOOLS, goggles_map, ik=goggles_ik)
    seeded = search_stances(targets, grid, GOGGLES_TOOLS, goggles_map, ik=goggles_ik, extra_seeds=2)
    assert set(home.indices(FEASIBLE)) <= set(seeded.indices(FEASIBLE))
    with pytest.raises(InvalidValueError):
        search_stances(targets, grid, GOGGLES_TOOLS, goggles_map, extra_seeds=-1)


def test_map_for_other_tools_is_refused(grippers_kin, goggles_map, grippers_ik):
    targets = _synthetic_targets(grippers_kin, arms=("right",))
    with pytest.raises(InvalidValueError, match="map"):
        search_stances(targets, _synthetic_grid(), TWO_GRIPPERS, goggles_map, ik=grippers_ik)
    with pytest.raises(InvalidValueError, match="tools"):
        search_stances(targets, _synthetic_grid(), GOGGLES_TOOLS, goggles_map, ik=grippers_ik)


def test_plot_is_written(grippers_kin, grippers_map, grippers_ik, tmp_path):
    result = search_stances(
        _synthetic_targets(grippers_kin), _synthetic_grid(), TWO_GRIPPERS, grippers_map,
        ik=grippers_ik,
    )  # fmt: skip
    for theta_index in (None, 0):
        path = plot_stance_grid(result, tmp_path / f"grid-{theta_index}.png", theta_index)
        assert path.stat().st_size > 10_000
    with pytest.raises(InvalidValueError):
        plot_stance_grid(result, tmp_path / "bad.png", theta_index=5)
