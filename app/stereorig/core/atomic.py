"""Atomic file writes: a temporary file in the target folder, fsync, then rename. The file gets
the mode a plain ``open()`` would give it (0666 less the umask: 0644 under the usual 022), or
keeps the mode of the file it replaces; mkstemp's private 0600 is not left behind."""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write *data* to *path* so that a crash leaves either the old file or the new one."""
    return atomic_write_with(path, lambda f: f.write(data))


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


def atomic_write_with(path: str | os.PathLike, writer: Callable) -> Path:
    """Call ``writer(fileobj)`` on a temporary binary file, then rename it onto *path*."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = _mode_for(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, mode)
        else:  # Windows: only the read-only bit exists
            os.chmod(tmp, mode)
        with os.fdopen(fd, "wb") as f:
            writer(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_image(path: str | os.PathLike, image, params: list[int] | None = None) -> Path:
    """Encode *image* with OpenCV by the file's extension and write it atomically."""
    import cv2

    path = Path(path)
    ok, buf = cv2.imencode(path.suffix or ".png", image, params or [])
    if not ok:
        from stereorig.core.errors import FormatError

        raise FormatError(f"could not encode an image as {path.suffix or '.png'}")
    return atomic_write_bytes(path, buf.tobytes())
