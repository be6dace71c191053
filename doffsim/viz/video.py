"""MP4 videos of conditions side by side (offscreen MuJoCo renderer, headless with EGL).

A :class:`Clip` is one condition's motion: the scene, its configurations
over time and, for a demonstration, the PPE parts' recorded world poses
(a demonstration keeps the person's joints and the parts' poses, not the
item's joints, so the parts are drawn where they were recorded).
:func:`write_side_by_side` renders every clip on a common clock (a clip
that ends early holds its last frame) and writes the panels next to each
other, each with its label, as one H.264 MP4 (imageio + its bundled ffmpeg).

    clips = [demonstration_clip(demo, "unassisted"),
             execution_clip(execution, "assisted (transfer)")]
    write_side_by_side("goggles.mp4", clips)
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from doffsim.context import RunContext
from doffsim.demo.replay import demonstration_scene
from doffsim.demo.types import Demonstration
from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.execute.execution import Execution
from doffsim.paths import check_output_path, write_atomically
from doffsim.validation import require
from doffsim.viz.render import VIEWS, free_camera, open_renderer

#: Frames per second of the videos (software GL renders ~15 frames/s of
#: 640 × 480 without shadows on a 2-core machine).
FPS = 15
#: Panel size [pixels] (multiples of 16, as H.264 wants).
PANEL_WIDTH, PANEL_HEIGHT = 640, 480


class Clip(NamedTuple):
    """One panel of a video.

    Attributes:
        model: The scene.
        times: Frame times [s] (n,), increasing.
        qpos: Scene configurations (n, nq).
        label: Text drawn in the panel's corner.
        lookat: Point the camera looks at, world frame (3,) [m].
        part_bodies: Body ids whose world poses ``part_poses`` overrides.
        part_poses: Their world poses (n, k, 4, 4) [m], or None.
    """

    model: mujoco.MjModel
    times: np.ndarray
    qpos: np.ndarray
    label: str
    lookat: np.ndarray
    part_bodies: tuple[int, ...] = ()
    part_poses: np.ndarray | None = None


def _lookat(stance) -> np.ndarray:
    """Half-way between the robot (world origin) and the person, at chest height [m]."""
    return np.array([0.5 * stance.x, 0.5 * stance.y, 1.1])


def demonstration_clip(demo: Demonstration, label: str = "unassisted",
                       context: RunContext | None = None) -> Clip:
    """The unassisted demonstration in its own scene (parts at their recorded poses)."""
    require("demo", demo, Demonstration, "Demonstration (see load_demonstration)")
    scene = demonstration_scene(demo, context)
    return Clip(scene.model, np.asarray(demo.times), scene.qpos, label, _lookat(demo.stance),
                scene.part_bodies, np.asarray(demo.part_poses))


def execution_clip(execution: Execution, label: str) -> Clip:
    """An executed plan (the person's own steps and the plan's frames, without the settling)."""
    require("execution", execution, Execution, "Execution (from execute_plan)")
    span = execution.procedure_span
    return Clip(execution.model, np.asarray(execution.times[span]), execution.qpos[span], label,
                _lookat(execution.plan.stance))


def _set_part_poses(model: mujoco.MjModel, data: mujoco.MjData, bodies: Sequence[int],
                    T_world_parts: np.ndarray) -> None:
    """Moves the parts' bodies and their geoms to recorded world poses (after kinematics)."""
    for body, T in zip(bodies, T_world_parts, strict=True):
        data.xpos[body], data.xmat[body] = T[:3, 3], T[:3, :3].ravel()
        start, count = model.body_geomadr[body], model.body_geomnum[body]
        for g in range(start, start + count):
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, model.geom_quat[g])
            data.geom_xpos[g] = T[:3, 3] + T[:3, :3] @ model.geom_pos[g]
            data.geom_xmat[g] = (T[:3, :3] @ R.reshape(3, 3)).ravel()


def _frames(clip: Clip, clock: np.ndarray, view: str, width: int, height: int) -> Iterator:
    """The clip's images at the clock's times (the frame at or before each time)."""
    model = clip.model
    data = mujoco.MjData(model)
    index = np.clip(np.searchsorted(clip.times, clock, side="right") - 1, 0, clip.times.size - 1)
    camera = free_camera(clip.lookat, view)
    option = mujoco.MjvOption()
    option.geomgroup[:] = [1, 1, 1, 0, 0, 0]
    with open_renderer(model, width, height) as renderer:
        for i in index:
            data.qpos[:] = clip.qpos[i]
            mujoco.mj_kinematics(model, data)
            if clip.part_poses is not None:
                _set_part_poses(model, data, clip.part_bodies, clip.part_poses[i])
            renderer.update_scene(data, camera, option)
            # Shadows and reflections triple the time of a software-rendered frame.
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            yield renderer.render()


def _label(image: np.ndarray, text: str, time: float) -> np.ndarray:
    picture = Image.fromarray(image)
    ImageDraw.Draw(picture).text((10, 8), f"{text}   t = {time:5.1f} s", fill=(255, 255, 255))
    return np.asarray(picture)


def write_side_by_side(path: str | os.PathLike[str], clips: Sequence[Clip], fps: int = FPS,
                       view: str = "side", width: int = PANEL_WIDTH,
                       height: int = PANEL_HEIGHT) -> Path:
    """Renders the clips next to each other on one clock and writes an MP4 (atomically).

    Args:
        path: The ``.mp4`` to write (folders are created).
        clips: One or more panels, left to right.
        fps: Frames per second.
        view: Camera, one of :data:`doffsim.viz.render.VIEWS`.
        width: Panel width [pixels], a multiple of 16.
        height: Panel height [pixels], a multiple of 16.

    Returns:
        The path written.

    Raises:
        DoffsimError: For no clips, a bad size, an unknown view, no OpenGL
            context, or a file that cannot be written.
    """
    if isinstance(clips, (str, bytes)) or not isinstance(clips, Sequence) or not all(
            isinstance(c, Clip) for c in clips):
        raise InvalidValueError("clips must be a sequence of Clip (demonstration_clip, "
                                f"execution_clip); got {clips!r:.60}")
    import imageio.v2 as imageio

    if not clips:
        raise InvalidValueError("a video needs at least one clip")
    if view not in VIEWS:
        raise unknown_name("view", view, VIEWS)
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0 or value % 16:
            raise InvalidValueError(f"{name} must be a positive multiple of 16 pixels; "
                                    f"got {value!r}")
    if isinstance(fps, bool) or not isinstance(fps, int) or fps <= 0:
        raise InvalidValueError(f"fps must be a positive integer; got {fps!r}")
    path = check_output_path(path, "video")
    duration = max(float(c.times[-1] - c.times[0]) for c in clips)
    clock = np.arange(0.0, duration + 0.5 / fps, 1.0 / fps)
    streams = [_frames(c, c.times[0] + clock, view, width, height) for c in clips]

    def write(tmp: Path) -> None:
        with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264",
                                quality=7, macro_block_size=16) as writer:
            for t, images in zip(clock, zip(*streams, strict=True), strict=True):
                writer.append_data(np.hstack([_label(im, c.label, t)
                                              for im, c in zip(images, clips, strict=True)]))

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomically(path, write)
    except OSError as exc:
        raise DoffsimError(f"cannot write {path}: {exc}") from exc
    return path
