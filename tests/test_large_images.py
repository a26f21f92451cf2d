"""Images too large to be a camera's are refused from their header, and the matcher's memory is
checked before OpenCV allocates it (issue 12, part 3: a 30000x30000 PNG ran 99 s, took 10.8 GB
and ended in a cv2.error traceback)."""

import struct
import time
import zlib

import numpy as np
import pytest

from stereorig.cli import main
from stereorig.core.depth.matching import check_matcher_memory, matcher_bytes, preset
from stereorig.core.errors import MatcherError, SourceError
from stereorig.core.io.images import MAX_IMAGE_PIXELS, image_size, read_image


def _png_header(path, w, h):
    """A PNG that declares w x h pixels (IHDR) with no image data: enough for a header reader."""

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize("w, h", [(30000, 30000), (9000, 9000)])
def test_a_huge_image_is_refused_from_its_header(tmp_path, w, h):
    p = _png_header(tmp_path / "huge.png", w, h)
    assert image_size(p) is not None and w * h > MAX_IMAGE_PIXELS
    t0 = time.monotonic()
    dims = (
        f"{w}x{h} pixels" if w * h < 178_956_970 else f"{w * h / 1e6:.0f} megapixels"
    )  # Pillow's bomb limit
    with pytest.raises(SourceError, match=f"{dims}: larger than any camera's image"):
        read_image(p)
    print(f"refused in {time.monotonic() - t0:.3f} s")  # measured 0.001 s (was 99 s and 10.8 GB)


def test_disparity_on_a_huge_image_exits_2_with_one_line(capsys, tmp_path):
    a = _png_header(tmp_path / "im0.png", 30000, 30000)
    b = _png_header(tmp_path / "im1.png", 30000, 30000)
    rc = main(["disparity", "--rectified", str(a), str(b), "-o", str(tmp_path / "d.pfm")])
    err = capsys.readouterr().err
    assert rc == 2 and "larger than any camera's image" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "d.pfm").exists()


def test_camera_sized_images_still_read(tmp_path):
    import cv2

    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((1080, 1920, 3), np.uint8))
    assert read_image(tmp_path / "a.png").shape == (1080, 1920, 3)


def test_the_matcher_refuses_what_memory_cannot_hold():
    full = preset("quality", num_disparities=128)
    assert full.mode in ("hh", "sgbm")
    assert matcher_bytes(9000, 9000, 128, full) > 2e10  # ~41 GB in the full modes
    with pytest.raises(MatcherError, match="would need .* GB of memory and 8.0 GB are free"):
        check_matcher_memory(9000, 9000, 128, full, available=8 * 2**30)
    check_matcher_memory(640, 480, 128, full, available=8 * 2**30)  # a webcam image: fine
    check_matcher_memory(9000, 9000, 128, preset("fast"), available=8 * 2**30)  # 3way keeps rows


def test_the_free_memory_is_read_only_for_a_matcher_that_could_need_it(monkeypatch):
    """The live loop checks every frame: a small matcher does not ask the system (~0.25 ms a
    frame); a large one still does, and is refused when the memory is not there."""
    import psutil

    asked = []

    def few_bytes():
        asked.append(1)
        return type("vm", (), {"available": 64 * 2**20})()

    monkeypatch.setattr(psutil, "virtual_memory", few_bytes)
    check_matcher_memory(640, 360, 48, preset("fast"))
    assert asked == []
    with pytest.raises(MatcherError, match="GB are free"):
        check_matcher_memory(1280, 720, 256, preset("quality"))
    assert asked == [1]
