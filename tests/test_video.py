"""MP4 videos: frames on a common clock, parts drawn at recorded poses, clear errors."""

import math

import imageio.v2 as imageio
import mujoco
import numpy as np
import pytest

from doffsim.errors import DoffsimError
from doffsim.scene.build import build_scene
from doffsim.scene.names import PPE_PREFIX
from doffsim.viz.video import Clip, _set_part_poses, write_side_by_side


@pytest.fixture(scope="module")
def scene():
    return build_scene("p50-female", (0.9, 0.0, math.pi), ppe="goggles")


def _clip(scene, seconds, label="a"):
    model, handle = scene
    times = np.arange(0.0, seconds + 1e-9, 0.1)
    qpos = np.repeat(handle.home_qpos[None], times.size, axis=0)
    return Clip(model, times, qpos, label, np.array([0.45, 0.0, 1.1]))


def test_panels_side_by_side_on_the_longer_clock(scene, tmp_path):
    path = write_side_by_side(tmp_path / "v.mp4", [_clip(scene, 0.4), _clip(scene, 1.0, "b")],
                              fps=5, width=64, height=48)
    reader = imageio.get_reader(path)
    frames = [f for f in reader]
    assert len(frames) == 6  # 0 … 1.0 s at 5 frames/s: the short clip holds its last frame
    assert frames[0].shape == (48, 128, 3)
    assert not list(tmp_path.glob(".*tmp*"))  # written atomically


def test_recorded_part_poses_move_the_parts_geoms(scene):
    model, _ = scene
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = model.body(PPE_PREFIX + "goggles").id
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = (0.3, 0.2, 1.0)
    _set_part_poses(model, data, [body], T[None])
    g = model.body_geomadr[body]
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, model.geom_quat[g])
    np.testing.assert_allclose(data.geom_xpos[g], T[:3, 3] + T[:3, :3] @ model.geom_pos[g],
                               atol=1e-12)
    np.testing.assert_allclose(data.geom_xmat[g].reshape(3, 3), T[:3, :3] @ R.reshape(3, 3),
                               atol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"width": 50}, "multiple of 16"),
    ({"fps": 0}, "fps"),
    ({"view": "aerial"}, "view"),
])
def test_bad_settings_are_clear_errors(scene, tmp_path, kwargs, message):
    with pytest.raises(DoffsimError, match=message):
        write_side_by_side(tmp_path / "v.mp4", [_clip(scene, 0.2)], **kwargs)


def test_no_clips_is_an_error(tmp_path):
    with pytest.raises(DoffsimError, match="at least one clip"):
        write_side_by_side(tmp_path / "v.mp4", [])
