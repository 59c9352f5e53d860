"""Atomic file writes: a temporary file in the same folder, then a rename,
so that a reader never sees a half-written file."""

import contextlib
import errno
import json
import math
import os
import stat
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def not_regular(path: str | os.PathLike) -> str | None:
    """What ``path`` is when it exists and is not a regular file ("a
    folder", "a symbolic link", "a FIFO", "a character device", ...), None
    when it is missing or a regular file. A symbolic link is not followed."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from None
    if stat.S_ISREG(mode):
        return None
    for test, what in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return what
    return "not a regular file"


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Writes ``data`` to ``path`` atomically, with the usual permissions
    (0666 minus the umask; mkstemp alone would leave 0600). The rename
    replaces a regular file only: a ``path`` that is a folder, a symbolic
    link, a FIFO, a device or a socket raises OSError (EEXIST) naming it,
    and is left as it was. Every OSError names ``path``, never the
    temporary file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    what = not_regular(path)
    if what is not None:
        raise OSError(
            errno.EEXIST,
            f"not a regular file ({what}); drake-el replaces regular files only",
            str(path),
        )
    try:
        # A short prefix: the temporary name must fit where ``path`` fits.
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:64]}.", suffix=".tmp")
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(path)) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        # Name the file asked for, not the temporary one.
        raise OSError(e.errno, e.strerror, str(path)) from e
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Writes ``text`` to ``path`` atomically, UTF-8 (see atomic_write_bytes)."""
    return atomic_write_bytes(path, text.encode())


def plain(x):
    """numpy scalars and arrays (recursively) as plain Python values, with
    non-finite floats as None: what JSON can hold."""
    import numpy as np

    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def write_json(path: str | os.PathLike, data) -> Path:
    """``data`` as indented JSON, atomically."""
    return atomic_write_text(path, json.dumps(plain(data), indent=2) + "\n")


# One writer per results folder: see lock_folder.
LOCK_NAME = ".drake_el.lock"
_LOCK_SCOPES: list[list[tuple[Path, int]]] = []


def holds_folder_locks(fn):
    """Decorates a function that writes results folders: the folders it
    locks with :func:`lock_folder` stay locked until it returns or raises
    (and no longer than its process lives, however it ends)."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        _LOCK_SCOPES.append([])
        try:
            return fn(*args, **kwargs)
        finally:
            for _, fd in _LOCK_SCOPES.pop():
                os.close(fd)  # closing the descriptor releases its flock

    return wrapper


def lock_folder(folder: str | os.PathLike, key: str = "--output") -> None:
    """Takes the folder for this process before it writes there: an
    exclusive ``flock`` on ``folder``/.drake_el.lock (created, with this
    process's id in it), held until the :func:`holds_folder_locks` function
    running returns. A folder this process holds already is not locked
    twice. The lock file stays; it holds no result.

    Raises:
        ScenarioError: another process holds the folder (a second study,
            reproduce or compare writing it), or the lock file cannot be
            opened (``key`` names the argument).
        RuntimeError: no holds_folder_locks function is running.
    """
    import fcntl

    from drake_el.scenario_error import ScenarioError

    if not _LOCK_SCOPES:
        raise RuntimeError("lock_folder: call it inside a @holds_folder_locks function")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    real = folder.resolve()
    if any(held == real for scope in _LOCK_SCOPES for held, _ in scope):
        return
    path = folder / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o666)
    except OSError as e:
        raise ScenarioError(f"{key}: cannot lock {folder}: {path}: {e.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
        os.close(fd)
        who = f" (process {holder})" if holder.isdigit() else ""
        raise ScenarioError(
            f"{key}: {folder} is being written by another drake-el run{who}; "
            "wait for it to end or choose another folder"
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _LOCK_SCOPES[-1].append((real, fd))
