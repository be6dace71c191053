"""Where doffsim's model files live, in a checkout and after ``pip install``."""

from __future__ import annotations

import contextlib
import functools
import importlib.resources
import os
import secrets
from collections.abc import Callable
from pathlib import Path

from doffsim.errors import DoffsimError


@functools.cache
def models_dir() -> Path:
    """Returns the ``models/`` folder (installed as the package ``doffsim_models``).

    Raises:
        DoffsimError: If the model files are missing from the installation.
    """
    checkout = Path(__file__).resolve().parent.parent / "models"
    candidates = [checkout]
    with contextlib.suppress(ModuleNotFoundError):  # a checkout run without installing
        candidates.append(Path(str(importlib.resources.files("doffsim_models"))))
    for path in candidates:
        if (path / "baxter_mjcf" / "baxter.xml").is_file():
            return path
    raise DoffsimError(
        "doffsim's model files were not found (looked in "
        + ", ".join(str(p) for p in candidates)
        + "); reinstall doffsim with `pip install -e .`"
    )


def baxter_mjcf_dir() -> Path:
    """Returns ``models/baxter_mjcf``."""
    return models_dir() / "baxter_mjcf"


def cache_dir() -> Path:
    """Returns the cache folder for converted meshes and hulls (created on demand).

    ``$DOFFSIM_CACHE`` if set, else ``~/.cache/doffsim``.
    """
    root = os.environ.get("DOFFSIM_CACHE")
    path = Path(root) if root else Path.home() / ".cache" / "doffsim"
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_text_atomically(path: str | os.PathLike[str], text: str) -> Path:
    """Writes a text file so that ``path`` is either the old file or the complete new one.

    The text goes to a temporary file in the same folder, is flushed to disk
    and moved over ``path`` with ``os.replace``.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    return path


def write_atomically(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """Lets ``write(tmp)`` fill a temporary file, then moves it over ``path``.

    The temporary file sits in the same folder and keeps ``path``'s suffix
    (writers such as ffmpeg choose the format by it); it is removed if
    ``write`` fails, so ``path`` is either the old file or the complete new one.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{secrets.token_hex(6)}.tmp{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    return path
