"""Recordings a technician can keep (issue 25 §6): a manifest with what replay needs, a summary
at Stop (written, dropped, missed), compact formats whose replay gives the same depth, and a full
disk that stops the recording with one sentence and no half-written pair."""

import errno
import json
import os
import time

import numpy as np
import pytest

from stereorig.core.acquire.recording import MANIFEST, Recorder, read_manifest
from stereorig.core.acquire.replay import ImageFolderSource, VideoPairSource, open_recording
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.errors import SourceError, StereorigError


@pytest.fixture(scope="module")
def rig_frames():
    rig = SyntheticRig(width=320, height=240).open()
    frames = [rig.read() for _ in range(8)]
    calib = rig.true_calibration()
    rig.close()
    return frames, calib


def _record(folder, frames, fmt="png", **kw):
    rec = Recorder(folder, fmt, source_name="synthetic rig", nominal_fps=30.0, **kw)
    for f in frames:
        assert rec.add_frame(f)
        time.sleep(0.02)  # the writer keeps up: nothing dropped
    return rec.close()


def test_a_recording_keeps_what_replay_needs(tmp_path, rig_frames):
    frames, calib = rig_frames
    s = _record(tmp_path / "rec", frames, calibration=calib)
    assert (s.written, s.dropped, s.source_gaps, s.error) == (8, 0, 0, "")
    m = json.loads((tmp_path / "rec" / MANIFEST).read_text())
    assert (
        m["complete"] and m["format"] == "png" and m["source"] == "synthetic rig" and m["size"] == [320, 240]
    )
    assert m["written"] == 8 and m["source_index"] == [f.index for f in frames]
    # capture times relative to the first pair, from the frames (not from when they were written)
    assert m["t"] == pytest.approx([f.timestamp - frames[0].timestamp for f in frames], abs=1e-6)
    assert m["calibration"] == "calibration.yaml" and (tmp_path / "rec" / "calibration.yaml").is_file()
    assert s.bytes == sum(p.stat().st_size for p in (tmp_path / "rec").glob("*/*.png"))
    # replay: the folder opens as it is, with its rate and times
    src = ImageFolderSource(tmp_path / "rec", None).open()
    assert len(src) == 8 and src.recorded_time(3) == pytest.approx(m["t"][3])
    assert src.recorded_fps == pytest.approx(m["measured_fps"]) and src.recorded_fps > 0
    got = src.read()
    assert np.array_equal(got.left, frames[0].left) and np.array_equal(got.right, frames[0].right)
    paced = open_recording(tmp_path / "rec")
    assert isinstance(paced, ImageFolderSource) and paced._fps == pytest.approx(m["measured_fps"])
    # the sentence at Stop says what was written and dropped
    text = s.sentence()
    assert "Recorded 8 pairs" in text and "0 dropped by the recorder" in text and "as PNG" in text


def test_the_summary_counts_drops_and_gaps(tmp_path, rig_frames):
    frames, _ = rig_frames
    rec = Recorder(tmp_path / "rec", "png", max_queue=1, nominal_fps=30.0)
    for i in range(40):  # far faster than PNG encoding: the queue of one overflows
        rec.add(frames[i % 8].left, frames[i % 8].right, t=i / 30, index=2 * i)  # every other frame
    s = rec.close()
    assert s.written + s.dropped == 40 and s.dropped > 0
    assert s.source_gaps == 39  # each pair after the first came 2 source frames after the one before
    assert f"{s.dropped} dropped by the recorder" in s.sentence() and "missed before it" in s.sentence()
    assert read_manifest(tmp_path / "rec")["dropped"] == s.dropped


def test_a_recording_never_writes_over_another(tmp_path, rig_frames):
    frames, _ = rig_frames
    _record(tmp_path / "rec", frames[:2])
    with pytest.raises(StereorigError, match="already holds a recording"):
        Recorder(tmp_path / "rec")


def test_ffv1_video_replays_the_same_pixels(tmp_path, rig_frames):
    frames, _ = rig_frames
    s = _record(tmp_path / "rec", frames, "ffv1")
    assert s.written == 8 and s.error == ""
    m = read_manifest(tmp_path / "rec")
    assert (m["left"], m["right"]) == ("left.mkv", "right.mkv") and m["bytes"] == s.bytes > 0
    with pytest.raises(SourceError, match="video recording"):
        ImageFolderSource(tmp_path / "rec", None).open()
    src = open_recording(tmp_path / "rec", fps=0).open()
    assert isinstance(src, VideoPairSource) and src.recorded_fps == pytest.approx(m["measured_fps"])
    for f in frames:
        got = src.read()
        assert np.array_equal(got.left, f.left) and np.array_equal(got.right, f.right)  # lossless


def test_jpeg_replay_depth_stays_near_the_png_one(tmp_path, rig_frames):
    from stereorig.core.depth.matching import preset
    from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions

    frames, calib = rig_frames
    _record(tmp_path / "png", frames[:3])
    s = _record(tmp_path / "jpg", frames[:3], "jpeg")
    assert read_manifest(tmp_path / "jpg")["jpeg_quality"] == 95 and "as JPEG" in s.sentence()
    pipe = DepthPipeline(calib, preset("fast", num_disparities=32), PipelineOptions(make_cloud=False))
    a, b = ImageFolderSource(tmp_path / "png", None).open(), ImageFolderSource(tmp_path / "jpg", None).open()
    for _ in range(3):
        fa, fb = a.read(), b.read()
        da, db = pipe.process(fa.left, fa.right).disparity, pipe.process(fb.left, fb.right).disparity
        both = np.isfinite(da) & np.isfinite(db)
        err = np.abs(da[both] - db[both])
        # measured (320x240 synthetic rig, fast preset): median 0.0 px, 95th percentile 0.06-0.19 px;
        # valid pixels within 2 %
        assert np.median(err) < 0.05 and np.percentile(err, 95) < 0.5
        assert abs(np.isfinite(db).mean() - np.isfinite(da).mean()) < 0.03


def test_a_full_disk_stops_the_recording_with_whole_pairs(tmp_path, rig_frames, monkeypatch):
    frames, _ = rig_frames
    rec = Recorder(tmp_path / "rec", "png")
    real_write, calls = os.write, []

    def write(fd, data):  # the disk fills up after 5 image files (2 pairs and a half)
        calls.append(1)
        if len(calls) > 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", write)
    for f in frames:
        rec.add_frame(f)
        time.sleep(0.03)
    deadline = time.monotonic() + 5
    while not rec.error and time.monotonic() < deadline:
        time.sleep(0.01)
    monkeypatch.setattr(os, "write", real_write)
    s = rec.close()
    assert s.written == 2 and s.error.startswith(f"cannot write in {tmp_path / 'rec'}: the disk is full")
    assert "the disk is full; 2 pairs kept; free some space" in s.error
    left, right = (
        sorted((tmp_path / "rec" / "left").iterdir()),
        sorted((tmp_path / "rec" / "right").iterdir()),
    )
    assert [p.name for p in left] == [p.name for p in right] == ["000001.png", "000002.png"]  # no half pair
    assert not list((tmp_path / "rec").rglob("*.tmp"))
    m = read_manifest(tmp_path / "rec")
    assert m["written"] == 2 and "disk is full" in m["error"] and "Stopped early" in s.sentence()


def test_a_video_recording_stops_before_the_disk_is_full(tmp_path, rig_frames, monkeypatch):
    """OpenCV's video writer does not say when the disk is full: the recorder looks at the free
    space itself (every 30 pairs, from the first) and stops below 64 MB."""
    import shutil
    from collections import namedtuple

    frames, _ = rig_frames
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10 * 2**20, 10 * 2**20))
    rec = Recorder(tmp_path / "rec", "ffv1")
    assert rec.add_frame(frames[0])
    deadline = time.monotonic() + 5
    while not rec.error and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not rec.add_frame(frames[1])  # stopped: nothing more is queued
    s = rec.close()
    assert (
        s.written == 0
        and s.dropped == 0
        and s.error.startswith(f"cannot write in {tmp_path / 'rec'}: the disk is full")
    )
    assert read_manifest(tmp_path / "rec")["error"] == s.error
