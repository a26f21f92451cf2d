"""Atomic file writes: a temporary file in the target folder, fsync, then rename. The file gets
the mode a plain ``open()`` would give it (0666 less the umask: 0644 under the usual 022), or
keeps the mode of the file it replaces; mkstemp's private 0600 is not left behind.

A write that fails because of where it goes (a full disk, a read-only disk, a folder that is not
ours: ENOSPC, EDQUOT, EROFS, EACCES, EPERM) raises :class:`~stereorig.core.errors.WriteError`, one
sentence naming the folder and what to do, and leaves nothing half-written: the temporary file is
removed and the target keeps its old content (or does not exist). :func:`atomic_write_files`
writes several files all or nothing (a pair is left + right, a scene several files)."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from stereorig.core.errors import WriteError

# the errors that say "not here" (the place), not "not this" (the data)
PLACE_ERRNOS = {
    getattr(errno, n): n for n in ("ENOSPC", "EDQUOT", "EROFS", "EACCES", "EPERM") if hasattr(errno, n)
}


def write_error(e: BaseException, folder) -> WriteError | None:
    """The WriteError an OSError stands for (a full or read-only disk...), else None."""
    if isinstance(e, WriteError):
        return e
    if isinstance(e, OSError) and e.errno in PLACE_ERRNOS:
        return WriteError(folder, PLACE_ERRNOS[e.errno], errno=e.errno)
    return None


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write *data* to *path* so that a crash leaves either the old file or the new one."""
    return atomic_write_files({path: data})[0]


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def current_umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux: /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore at once
    os.umask(mask)
    return mask


def _mode_for(path: Path) -> int:
    try:
        return stat.S_IMODE(path.stat().st_mode)  # replacing a file: keep its mode
    except OSError:
        return 0o666 & ~current_umask()


def _unlink(p) -> None:
    try:
        os.unlink(p)
    except OSError:
        pass


def _temporary(path: Path) -> tuple[int, str]:
    """A temporary file beside *path*, with the mode *path* will have."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = _mode_for(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, mode)
        else:  # Windows: only the read-only bit exists
            os.chmod(tmp, mode)
    except BaseException:
        os.close(fd)
        _unlink(tmp)
        raise
    return fd, tmp


def _write_fd(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]
    os.fsync(fd)


def atomic_write_files(files: Mapping) -> list[Path]:
    """Write ``{path: bytes}`` all or nothing: every file goes to a temporary beside it (fsynced)
    before any is renamed into place; if one fails, every temporary is removed and none of the
    targets is touched. A failure of the renames themselves (which allocate nothing) removes the
    files this call had created. Returns the paths in the order given."""
    staged: list[tuple[Path, str]] = []
    done: list[tuple[Path, bool]] = []
    path = None
    try:
        for p, data in files.items():
            path = Path(p)
            fd, tmp = _temporary(path)
            staged.append((path, tmp))
            try:
                _write_fd(fd, data)
            finally:
                os.close(fd)
        for path, tmp in staged:
            existed = path.exists()
            os.replace(tmp, path)
            done.append((path, existed))
    except BaseException as e:
        for _, tmp in staged:
            _unlink(tmp)
        for p, existed in done:
            if not existed:
                _unlink(p)
        we = write_error(e, path.parent if path is not None else "?")
        if we is not None:
            raise we from e
        raise
    return [Path(p) for p in files]


def atomic_write_with(path: str | os.PathLike, writer: Callable) -> Path:
    """Call ``writer(fileobj)`` on a temporary binary file, then rename it onto *path*."""
    path = Path(path)
    tmp = None
    try:
        fd, tmp = _temporary(path)
        with os.fdopen(fd, "wb") as f:
            writer(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        if tmp is not None:
            _unlink(tmp)
        we = write_error(e, path.parent)
        if we is not None:
            raise we from e
        raise
    return path


def encode_image(path: str | os.PathLike, image, params: list[int] | None = None) -> bytes:
    """*image* encoded by OpenCV in the format *path*'s extension names."""
    import cv2

    suffix = Path(path).suffix or ".png"
    ok, buf = cv2.imencode(suffix, image, params or [])
    if not ok:
        from stereorig.core.errors import FormatError

        raise FormatError(f"could not encode an image as {suffix}")
    return buf.tobytes()


def atomic_write_image(path: str | os.PathLike, image, params: list[int] | None = None) -> Path:
    """Encode *image* with OpenCV by the file's extension and write it atomically."""
    return atomic_write_bytes(path, encode_image(path, image, params))


def ensure_free_space(folder: str | os.PathLike, need_bytes: int) -> None:
    """WriteError (the disk is full) if *folder*'s disk has less than *need_bytes* free: for
    writers that cannot see a full disk themselves (OpenCV's video writer drops frames silently)."""
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    if free < need_bytes:
        raise WriteError(folder, "ENOSPC")


@contextmanager
def staged_folder(folder: str | os.PathLike) -> Iterator[Path]:
    """All or nothing for writers that take a path: yield a hidden temporary folder inside
    *folder*; what was written there is moved into *folder* when the block ends, or removed
    with the folder (and nothing in *folder* touched) if it raises. Full or read-only disks
    raise WriteError naming *folder*."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".staged.", dir=folder))
    except OSError as e:
        raise write_error(e, folder) or e from None
    moved: list[tuple[Path, bool]] = []
    try:
        yield stage
        for f in sorted(stage.iterdir()):
            target = folder / f.name
            existed = target.exists()
            os.replace(f, target)
            moved.append((target, existed))
    except BaseException as e:
        for p, existed in moved:
            if not existed:
                _unlink(p)
        we = write_error(e, folder)
        if we is not None:
            raise WriteError(folder, we.errno_name, errno=we.errno) from e  # the folder asked for
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
