"""Rerun recordings: files verify, entity layout, conventions, input checks."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.viz.record import SceneRecorder, record_scene

SMALL_XML = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" group="0"/>
    <body name="link" pos="0.1 0.2 0.3">
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom name="cap" type="capsule" fromto="0.05 0 0.02  0.25 0 0.02" size="0.03" group="2"/>
      <geom name="box" type="box" size="0.1 0.05 0.02" pos="0 0 0.1" group="2" rgba="1 0 0 1"/>
      <geom type="sphere" size="0.04" group="2"/>
      <geom type="ellipsoid" size="0.04 0.05 0.06" group="2"/>
      <geom type="cylinder" size="0.02 0.1" group="2"/>
      <geom name="tet" type="mesh" mesh="tet" pos="0.3 0 0" group="2"/>
      <geom name="hull" type="box" size="0.12 0.12 0.12" group="3"/>
    </body>
    <body name="human/arm" pos="1 0 0">
      <joint name="human/slide" type="slide" axis="1 0 0"/>
      <geom type="sphere" size="0.05" group="2"/>
    </body>
    <body name="ppe/goggles" pos="0 1 1">
      <freejoint/>
      <geom type="box" size="0.02 0.02 0.02" group="2"/>
      <body name="ppe/band" pos="0 0 0.05">
        <joint type="hinge" axis="0 1 0"/>
        <geom type="capsule" size="0.005 0.03" group="2"/>
      </body>
    </body>
    <body name="bin/person" pos="0.5 -0.5 0">
      <geom type="box" size="0.18 0.18 0.005" group="0" rgba="0.85 0.75 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def small() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(SMALL_XML)


def _qpos(model: mujoco.MjModel, n: int) -> np.ndarray:
    return np.tile(model.qpos0, (n, 1))


def _rerun_cli() -> str:
    exe = Path(sys.executable).parent / "rerun"
    found = str(exe) if exe.exists() else shutil.which("rerun")
    if found is None:
        pytest.skip("the rerun CLI is not installed")
    return found


def _verify(path: Path) -> None:
    result = subprocess.run(
        [_rerun_cli(), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def _read(path: Path) -> dict[str, list]:
    """Entity path -> its record batches (first recording in the file)."""
    out: dict[str, list] = {}
    for chunk in rr.chunk.RrdReader(path).stream().to_chunks():
        out.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return out


def _column(batches: list, name: str) -> np.ndarray:
    """One column of an entity (all its chunks), one row per logged row."""
    rows = []
    for rb in batches:
        if name in rb.schema.names:
            column = rb.column(name)
            if pa.types.is_duration(column.type):  # the time index, as nanoseconds
                rows += column.cast(pa.int64()).to_pylist()
            else:
                rows += column.to_pylist()
    return np.array([r[0] if isinstance(r, list) and len(r) == 1 else r for r in rows])


def _rot(xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = xyzw
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.array([w, x, y, z], dtype=float))
    return mat.reshape(3, 3)


# -- files -------------------------------------------------------------------


def test_small_recording_verifies_and_has_layout(small, tmp_path):
    n = 26
    times = np.linspace(0.0, 0.5, n)
    qpos = _qpos(small, n)
    qpos[:, 0] = np.linspace(0.0, 1.0, n)
    path = tmp_path / "small.rrd"
    out = record_scene(
        small,
        path,
        times,
        qpos,
        series={"hands_to_face": 0.2 + 0.1 * times, "reba": (times[::5], np.arange(6.0))},
        markers={"segments": ([0.1, 0.3], ["grasp", "release"])},
        stance=(0.8, 0.0, math.pi),
        reference_lines={"hands_to_face/epsilon_d": 0.1},
    )
    assert out == path and path.is_file()
    assert not list(tmp_path.glob(".*tmp")), "the temporary file was left behind"
    _verify(path)
    entities = _read(path)
    for expected in (
        "/world",
        "/world/robot/link",
        "/world/robot/link/cap",
        "/world/robot/link/box",
        "/world/robot/link/tet",
        "/world/human/arm",
        "/world/ppe/goggles/goggles",
        "/world/ppe/goggles/band",
        "/world/scene/bin/person",
        "/world/scene/world/floor",
        "/world/stance",
        "/metrics/hands_to_face",
        "/metrics/hands_to_face/epsilon_d",
        "/metrics/reba",
        "/markers/segments",
    ):
        assert expected in entities, expected
    assert not any("hull" in e for e in entities), "collision geoms are off by default"
    # Moving bodies over the whole time range, in nanoseconds of duration.
    for body in ("/world/robot/link", "/world/human/arm", "/world/ppe/goggles/band"):
        t = _column(entities[body], "time")
        assert t.min() == 0 and t.max() == 500_000_000 and t.size == n
    # Static bodies and geometry carry no timeline.
    for rb in entities["/world/scene/bin/person"] + entities["/world/robot/link/cap"]:
        assert "time" not in rb.schema.names
    np.testing.assert_allclose(_column(entities["/metrics/reba"], "Scalars:scalars"), np.arange(6))
    ref = entities["/metrics/hands_to_face/epsilon_d"]
    np.testing.assert_allclose(_column(ref, "Scalars:scalars"), [0.1, 0.1])
    np.testing.assert_array_equal(_column(ref, "time"), [0, 500_000_000])
    markers = entities["/markers/segments"]
    assert list(_column(markers, "TextLog:text")) == ["grasp", "release"]
    np.testing.assert_array_equal(_column(markers, "time"), [100_000_000, 300_000_000])
    # The stance: at (0.8, 0) on the floor, yawed by pi (facing -x).
    stance = entities["/world/stance"]
    np.testing.assert_allclose(_column(stance, "Transform3D:translation")[0], [0.8, 0, 0])
    np.testing.assert_allclose(
        _rot(_column(stance, "Transform3D:quaternion")[0]) @ [1, 0, 0], [-1, 0, 0], atol=1e-6
    )
    # Shapes: the primitive kinds and the box's colour.
    box = entities["/world/robot/link/box"]
    np.testing.assert_allclose(_column(box, "Boxes3D:half_sizes")[0], [0.1, 0.05, 0.02])
    assert _column(box, "Boxes3D:colors")[0] == 0xFF0000FF
    kinds = {c for rbs in entities.values() for rb in rbs for c in rb.schema.names}
    for archetype in ("Boxes3D", "Ellipsoids3D", "Capsules3D", "Cylinders3D", "Mesh3D"):
        assert any(c.startswith(archetype + ":") for c in kinds), archetype


def test_quaternions_are_xyzw(small, tmp_path):
    """A body yawed 90 degrees about z is logged as (x, y, z, w) = (0, 0, 0.7071, 0.7071)."""
    qpos = _qpos(small, 2)
    qpos[1, 0] = math.pi / 2
    path = tmp_path / "quat.rrd"
    with SceneRecorder(small, path, blueprint=False) as rec:
        rec.log_frames([0.0, 1.0], qpos)
    link = _read(path)["/world/robot/link"]
    quat = _column(link, "Transform3D:quaternion")
    np.testing.assert_allclose(quat[0], [0, 0, 0, 1], atol=1e-9)
    np.testing.assert_allclose(quat[1], [0, 0, math.sqrt(0.5), math.sqrt(0.5)], atol=1e-9)
    np.testing.assert_allclose(_column(link, "Transform3D:translation")[1], [0.1, 0.2, 0.3])


def test_capsule_and_mesh_land_where_mujoco_puts_them(small, tmp_path):
    """Composing the logged transforms reproduces MuJoCo's capsule ends and mesh vertices."""
    yaw = 0.7
    qpos = _qpos(small, 1)
    qpos[0, 0] = yaw
    path = tmp_path / "shapes.rrd"
    with SceneRecorder(small, path) as rec:
        rec.log_frames([0.0], qpos)
    entities = _read(path)
    body = entities["/world/robot/link"]
    R_body = _rot(_column(body, "Transform3D:quaternion")[0])
    p_body = _column(body, "Transform3D:translation")[0]

    def to_world(entity: str, local: np.ndarray) -> np.ndarray:
        rbs = entities[entity]
        R = _rot(_column(rbs, "Transform3D:quaternion")[0])
        p = _column(rbs, "Transform3D:translation")[0]
        return (R_body @ (R @ np.asarray(local).T + p[:, None]) + p_body[:, None]).T

    data = mujoco.MjData(small)
    data.qpos[:] = qpos[0]
    mujoco.mj_kinematics(small, data)
    cap = small.geom("cap").id
    half = small.geom_size[cap, 1]
    axis = data.geom_xmat[cap].reshape(3, 3)[:, 2]
    ends = [data.geom_xpos[cap] - half * axis, data.geom_xpos[cap] + half * axis]
    capsule = entities["/world/robot/link/cap"]
    start = _column(capsule, "Capsules3D:translations")[0]
    length = _column(capsule, "Capsules3D:lengths")[0]
    np.testing.assert_allclose(start, [0, 0, -half])
    np.testing.assert_allclose(length, 2 * half)
    logged = to_world(
        "/world/robot/link/cap", np.array([start, start + np.array([0.0, 0.0, length])])
    )
    np.testing.assert_allclose(logged, ends, atol=1e-6)
    # fromto="0.05 0 0.02 0.25 0 0.02" in the body frame, yawed.
    c, s = math.cos(yaw), math.sin(yaw)
    expected = [[0.1 + c * x, 0.2 + s * x, 0.32] for x in (0.05, 0.25)]
    np.testing.assert_allclose(sorted(logged.tolist()), sorted(expected), atol=1e-6)
    # The tetrahedron's vertices, given in the geom frame at pos 0.3 along x.
    mesh = entities["/world/robot/link/tet"]
    vertices = np.array(_column(mesh, "Mesh3D:vertex_positions")[0].tolist())
    world = to_world("/world/robot/link/tet", vertices)
    local = np.array([[0.3, 0, 0], [0.4, 0, 0], [0.3, 0.1, 0], [0.3, 0, 0.1]])
    R_yaw = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    want = local @ R_yaw.T + np.array([0.1, 0.2, 0.3])
    assert len(world) == 4
    for v in want:
        assert np.min(np.linalg.norm(world - v, axis=1)) < 1e-5


def test_multi_column_series_and_blueprint(small, tmp_path):
    times = np.linspace(0.0, 1.0, 5)
    values = np.c_[times, 2 * times]
    with SceneRecorder(small, tmp_path / "bp.rrd") as rec:
        path = rec.log_series("hands_to_face/sides", times, values, labels=["left", "right"])
        assert path == "metrics/hands_to_face/sides"
        with pytest.raises(InvalidValueError, match="2 columns but 1 labels"):
            rec.log_series("bad", times, values, labels=["one"])
    np.testing.assert_allclose(
        np.stack(
            _column(_read(tmp_path / "bp.rrd")["/metrics/hands_to_face/sides"], "Scalars:scalars")
        ),
        values,
    )
    assert len(rr.chunk.RrdReader(tmp_path / "bp.rrd").blueprints()) == 1
    with SceneRecorder(small, tmp_path / "nobp.rrd", blueprint=False):
        pass
    assert rr.chunk.RrdReader(tmp_path / "nobp.rrd").blueprints() == []


def test_collision_geoms_on_request(small, tmp_path):
    path = tmp_path / "collision.rrd"
    with SceneRecorder(small, path, collision=True, entity_root="run1"):
        pass
    entities = _read(path)
    assert "/run1/world/robot/link/collision/hull" in entities
    assert "/run1/world/robot/link/cap" in entities


def test_two_recorders_write_independent_files(small, tmp_path):
    times = np.linspace(0.0, 1.0, 11)
    a = SceneRecorder(small, tmp_path / "a.rrd", recording_id="rec-a")
    b = SceneRecorder(small, tmp_path / "b.rrd", recording_id="rec-b", application_id="other")
    a.log_series("only_a", times, times)
    b.log_series("only_b", times, -times)
    a.log_frames(times, _qpos(small, 11))
    b.log_frames(times[:3], _qpos(small, 3))
    assert a.close() == tmp_path / "a.rrd"
    b.close()
    for name, rid, app, mine, other in (
        ("a.rrd", "rec-a", "doffsim", "/metrics/only_a", "/metrics/only_b"),
        ("b.rrd", "rec-b", "other", "/metrics/only_b", "/metrics/only_a"),
    ):
        _verify(tmp_path / name)
        (store,) = rr.chunk.RrdReader(tmp_path / name).recordings()
        assert store.recording_id == rid and store.application_id == app
        entities = _read(tmp_path / name)
        assert mine in entities and other not in entities
    assert _column(_read(tmp_path / "b.rrd")["/world/robot/link"], "time").size == 3


def test_file_appears_only_on_close_and_not_on_error(small, tmp_path):
    path = tmp_path / "late.rrd"
    rec = SceneRecorder(small, path)
    rec.log_frames([0.0, 0.1], _qpos(small, 2))
    assert not path.exists()
    rec.close()
    assert path.is_file()
    assert rec.close() == path  # idempotent
    with pytest.raises(DoffsimError, match="closed"):
        rec.log_frames([0.0], _qpos(small, 1))
    failed = tmp_path / "failed.rrd"
    with pytest.raises(RuntimeError), SceneRecorder(small, failed):
        raise RuntimeError("boom")
    assert not failed.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["late.rrd"]


def test_full_scene_recording(tmp_path):
    from doffsim.scene.build import build_scene

    model, handle = build_scene("p50-female", (0.8, 0.0, math.pi), ppe="goggles")
    n = 501  # 10 s at 50 Hz
    times = np.arange(n) / 50.0
    qpos = np.tile(handle.home_qpos, (n, 1))
    qpos[:, handle.arms["left"].qpos] += 0.3 * np.sin(times)[:, None]
    path = tmp_path / "scene.rrd"
    with SceneRecorder(model, path) as rec:
        rec.log_frames(times, qpos)
        rec.log_series("hands_to_face", times, 0.3 + 0.1 * np.cos(times))
        rec.log_reference_line("hands_to_face/epsilon_d", 0.1)
    assert rec.moving_bodies.size > 30
    _verify(path)
    entities = _read(path)
    for expected in (
        "/world/robot/left_upper_shoulder",
        "/world/robot/right_suction_cup",
        "/world/human/head",
        "/world/human/pelvis",
        "/world/ppe/goggles/goggles",
        "/world/ppe/goggles/band",
        "/world/scene/bin/person",
        "/world/scene/world/floor",
    ):
        assert expected in entities, expected
    t = _column(entities["/world/robot/left_wrist"], "time")
    assert t.min() == 0 and t.max() == 10_000_000_000 and t.size == n


# -- bad inputs ----------------------------------------------------------------


def test_bad_frames_are_rejected(small, tmp_path):
    with SceneRecorder(small, tmp_path / "bad.rrd") as rec:
        with pytest.raises(InvalidValueError, match=rf"qpos must have shape \(2, {small.nq}\)"):
            rec.log_frames([0.0, 0.1], np.zeros((2, small.nq + 1)))
        with pytest.raises(InvalidValueError, match="strictly increasing"):
            rec.log_frames([0.0, 0.2, 0.2], _qpos(small, 3))
        with pytest.raises(InvalidValueError, match="strictly increasing"):
            rec.log_frames([0.3, 0.1], _qpos(small, 2))
        with pytest.raises(InvalidValueError, match=rf"shape \(3, {small.nq}\)"):
            rec.log_frames([0.0, 0.1, 0.2], _qpos(small, 2))
        with pytest.raises(InvalidValueError, match="finite"):
            rec.log_frames([0.0, np.nan], _qpos(small, 2))
        q = _qpos(small, 1)
        q[0, 0] = np.inf
        with pytest.raises(InvalidValueError, match="finite"):
            rec.log_frames([0.0], q)
        with pytest.raises(InvalidValueError, match="needs a time span"):
            rec.log_reference_line("eps", 0.1)
        with pytest.raises(InvalidValueError, match="one label per time"):
            rec.log_markers("segments", [0.1, 0.2], ["only one"])
        with pytest.raises(InvalidValueError, match="series name"):
            rec.log_series("", [0.0], [1.0])
        with pytest.raises(InvalidValueError, match=r"values must have shape \(2,\)"):
            rec.log_series("x", [0.0, 1.0], [1.0, 2.0, 3.0])


@pytest.mark.parametrize("where", ["missing-folder", "folder", "under-a-file"])
def test_unwritable_paths_are_rejected(small, tmp_path, where):
    (tmp_path / "file.txt").write_text("x")
    path = {
        "missing-folder": tmp_path / "nope" / "x.rrd",
        "folder": tmp_path,
        "under-a-file": tmp_path / "file.txt" / "x.rrd",
    }[where]
    with pytest.raises(InvalidValueError, match=r"cannot write|is a folder"):
        SceneRecorder(small, path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


def test_bad_model_is_rejected(tmp_path):
    with pytest.raises(InvalidValueError, match="MjModel"):
        SceneRecorder("model.xml", tmp_path / "x.rrd")  # type: ignore[arg-type]
