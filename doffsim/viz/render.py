"""Offscreen pictures of a scene (headless: MUJOCO_GL=egl)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from PIL import Image

from doffsim.errors import DoffsimError, InvalidValueError, unknown_name
from doffsim.paths import check_output_path, write_atomically
from doffsim.validation import require


class View(NamedTuple):
    """A free camera looking at a point.

    Attributes:
        azimuth: Camera azimuth [deg] (MuJoCo convention).
        elevation: Camera elevation [deg].
        distance: Distance to the look-at point [m].
    """

    azimuth: float
    elevation: float
    distance: float


VIEWS = {
    "three-quarter": View(60.0, -15.0, 3.0),
    "side": View(90.0, -8.0, 3.0),
    "front": View(180.0, -10.0, 3.2),
    "top": View(180.0, -89.0, 3.2),
    "closeup": View(20.0, -10.0, 1.3),
}


def free_camera(lookat: np.ndarray, view: str) -> mujoco.MjvCamera:
    """A free camera on one of :data:`VIEWS`, looking at ``lookat`` (world frame) [m].

    Raises:
        UnknownNameError: For an unknown view.
    """
    if view not in VIEWS:
        raise unknown_name("view", view, VIEWS)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = lookat
    camera.azimuth, camera.elevation, camera.distance = VIEWS[view]
    return camera


def open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer of ``width`` × ``height`` pixels (use it as a context manager).

    Raises:
        DoffsimError: For a size beyond the model's offscreen buffer, or no
            OpenGL context (set MUJOCO_GL=egl when headless).
    """
    limit = (model.vis.global_.offwidth, model.vis.global_.offheight)
    if not (0 < width <= limit[0] and 0 < height <= limit[1]):
        raise DoffsimError(
            f"image size {width}x{height} is not valid; the model's offscreen buffer "
            f"allows up to {limit[0]}x{limit[1]} pixels"
        )
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # MuJoCo raises FatalError and others without a display.
        raise DoffsimError(
            f"no OpenGL context for rendering ({exc}); run headless with MUJOCO_GL=egl "
            f"(MUJOCO_GL is {os.environ.get('MUJOCO_GL', 'unset')})"
        ) from exc


def render_image(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    lookat: np.ndarray,
    view: str = "three-quarter",
    width: int = 1280,
    height: int = 960,
    show_collision: bool = False,
    ghost_geoms: np.ndarray | None = None,
) -> np.ndarray:
    """Renders one RGB frame (height, width, 3) of the current state.

    Args:
        model: The compiled model.
        data: Its state (forward kinematics must be current).
        lookat: Point the camera looks at, in the world frame [m].
        view: One of :data:`VIEWS`.
        width: Image width [pixels]; at most the model's offscreen width.
        height: Image height [pixels]; at most the model's offscreen height.
        show_collision: Also draw the collision geoms (group 3).
        ghost_geoms: Geoms drawn see-through (alpha 0.15), e.g. the robot in
            front of a close-up of the person.

    Raises:
        DoffsimError: For an unknown view, a size beyond the offscreen
            buffer, or no OpenGL context (set MUJOCO_GL=egl when headless).
    """
    require("model", model, mujoco.MjModel)
    require("data", data, mujoco.MjData)
    camera = free_camera(lookat, view)
    with open_renderer(model, width, height) as renderer:
        option = mujoco.MjvOption()
        option.geomgroup[:] = [1, 1, 1, int(show_collision), 0, 0]
        saved = None
        if ghost_geoms is not None and len(ghost_geoms):
            saved = model.geom_rgba[ghost_geoms, 3].copy()
            model.geom_rgba[ghost_geoms, 3] = np.minimum(saved, 0.15)
        try:
            renderer.update_scene(data, camera, option)
            return renderer.render().copy()
        finally:
            if saved is not None:
                model.geom_rgba[ghost_geoms, 3] = saved


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Writes an RGB image as PNG, creating the folder.

    Raises:
        DoffsimError: If the file cannot be written.
    """
    path = check_output_path(path, "picture")
    if path.suffix.lower() != ".png":
        raise InvalidValueError(f"the picture {str(path)!r} is written as PNG; name it *.png")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DoffsimError(f"cannot write {path}: {exc}") from exc
    return write_atomically(path, lambda tmp: Image.fromarray(image).save(tmp, format="PNG"),
                            "picture")
