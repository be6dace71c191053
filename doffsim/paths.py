"""Where doffsim's model files live, in a checkout and after ``pip install``."""

from __future__ import annotations

import contextlib
import functools
import importlib.resources
import json
import os
import secrets
import stat
from collections.abc import Callable
from pathlib import Path

from doffsim.errors import DoffsimError, InvalidValueError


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


def check_path_text(path: object, what: str = "file") -> str:
    """``path``'s text: a ``str`` or ``os.PathLike`` naming something, on one line.

    Raises:
        InvalidValueError: For another type, a bytes path, an empty one or a
            control character (NUL has no file, a newline splits a message).
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise InvalidValueError(
            f"the {what} path must be a str or os.PathLike; got {type(path).__name__}")
    text = os.fspath(path)
    if not isinstance(text, str):
        raise InvalidValueError(f"the {what} path must be text (str); got {type(text).__name__}")
    if not text.strip():
        raise InvalidValueError(f"the {what} path is empty; name a file, e.g. out/result")
    if any(ord(c) < 32 for c in text):
        raise InvalidValueError(f"the {what} path {text!r} holds a control character")
    return text


def is_regular_file(path: Path, where: str) -> bool:
    """Whether ``path`` is a regular file to read (a FIFO would block, a device never end).

    Raises:
        InvalidValueError: ``"<where> cannot be read: ..."`` for a path the OS
            refuses to look at (a name too long, a NUL byte).
    """
    try:
        return Path(path).is_file()
    except (OSError, ValueError) as exc:
        raise InvalidValueError(f"{where} cannot be read: {exc}") from exc


def check_output_path(path: object, what: str = "output file") -> Path:
    """``path`` as a :class:`~pathlib.Path` that a doffsim writer may replace.

    A writer puts its file next to ``path`` and renames it over ``path``;
    that is right for a new name or an existing regular file and wrong for
    anything else, which the rename would replace. A symbolic link is
    followed: the path returned is its target, so the link stays and its
    target gets the new file.

    Args:
        path: Where to write.
        what: What is written, for messages (``"plan file"``, ``"picture"``).

    Raises:
        InvalidValueError: For a path that is not a ``str`` or
            ``os.PathLike``, is empty, names a folder (``/``, a trailing
            separator, an existing folder), names an existing device, FIFO
            or socket, or sits in something that is not a folder.
    """
    text = check_path_text(path, what)
    if text.endswith(("/", os.sep)) or Path(text).name in ("", ".", ".."):
        raise InvalidValueError(f"the {what} path {text!r} names a folder, not a file")
    out = Path(text)
    if out.is_symlink():  # write through the link: the rename would replace the link itself
        out = Path(os.path.realpath(out))
    try:
        mode = os.stat(out).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:  # a parent that is a file, a loop of links, a name too long
        raise InvalidValueError(f"cannot write the {what} {text!r}: {exc.strerror or exc}") from exc
    if mode is not None and not stat.S_ISREG(mode):
        kind = ("a folder" if stat.S_ISDIR(mode) else "a character device"
                if stat.S_ISCHR(mode) else "a block device" if stat.S_ISBLK(mode)
                else "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "not a regular file")
        raise InvalidValueError(f"the {what} path {text!r} is {kind}; doffsim writes only "
                                "new files or replaces regular ones")
    parent = out.parent
    if parent.exists() and not parent.is_dir():
        raise InvalidValueError(f"cannot write the {what} {text!r}: {parent} is not a folder")
    return out


def check_writable(path: object, what: str = "output file", makes_folder: bool = False) -> Path:
    """:func:`check_output_path`, and the folder that will hold ``path`` can be written.

    For a command to refuse an output before its work, not after it.

    Args:
        path: Where to write.
        what: What is written, for messages.
        makes_folder: The writer creates missing folders (a picture): the
            nearest existing folder above ``path`` must be writable. Else
            ``path``'s own folder must exist and be writable.

    Raises:
        InvalidValueError: As :func:`check_output_path`, or for a folder that
            is missing or cannot be written.
    """
    out = check_output_path(path, what)
    if not makes_folder and not out.parent.is_dir():
        raise InvalidValueError(f"cannot write the {what} {str(out)!r}: the folder "
                                f"{str(out.parent)!r} does not exist")
    folder = out.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise InvalidValueError(f"cannot write the {what} {str(out)!r}: the folder {str(folder)!r}"
                                " is not writable")
    return out


def read_json(path: str | os.PathLike[str], what: str) -> object:
    """The JSON value a regular file holds.

    Args:
        path: The file.
        what: How messages name it (``"unit file a.json"``).

    Raises:
        InvalidValueError: For a path that is not a regular file (a FIFO
            would block the read), a file that cannot be read, or text that
            is not JSON.
    """
    if not is_regular_file(path, what):
        raise InvalidValueError(f"{what} is not a regular file")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:  # RecursionError: absurd nesting
        raise InvalidValueError(f"{what} cannot be read as JSON ({exc})") from exc


def write_text_atomically(path: str | os.PathLike[str], text: str,
                          what: str = "output file") -> Path:
    """Writes a text file so that ``path`` is either the old file or the complete new one.

    The text goes to a temporary file in the same folder, is flushed to disk
    and moved over ``path`` with ``os.replace``.

    Raises:
        InvalidValueError: For a path :func:`check_output_path` refuses, or a
            file that cannot be written.
    """
    def write(tmp: Path) -> None:
        with open(tmp, "x", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())

    return write_atomically(path, write, what, suffix=False)


def write_atomically(path: str | os.PathLike[str], write: Callable[[Path], None],
                     what: str = "output file", suffix: bool = True) -> Path:
    """Lets ``write(tmp)`` fill a temporary file, then moves it over ``path``.

    The temporary file sits in the same folder and, with ``suffix``, keeps
    ``path``'s suffix (writers such as ffmpeg or matplotlib choose the
    format by it); it is removed if ``write`` fails, so ``path`` is either
    the old file or the complete new one.

    Raises:
        InvalidValueError: For a path :func:`check_output_path` refuses, or
            an ``OSError`` while writing (missing folder, permissions, full disk).
    """
    path = check_output_path(path, what)
    end = path.suffix if suffix else ""
    tmp = path.with_name(f".{path.stem if suffix else path.name}.{secrets.token_hex(6)}.tmp{end}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise InvalidValueError(f"cannot write the {what} {str(path)!r}: "
                                f"{exc.strerror or exc}") from exc
    finally:
        with contextlib.suppress(FileNotFoundError, OSError):
            tmp.unlink()
    return path
