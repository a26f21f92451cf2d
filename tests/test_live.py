"""The live loop without Qt: one-slot buffers, reader taps, and processors with several workers."""

import os
import sys
import threading
import time

import numpy as np
import pytest

from stereorig.core.acquire.live import LatestSlot, Processor, RateMeter, ShownStats, SourceReader
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.depth.matching import preset
from stereorig.core.depth.pipeline import DepthPipeline


def _feed(slot: LatestSlot, n: int, period_s: float):
    for i in range(n):
        slot.put(i)
        time.sleep(period_s)


def test_two_workers_process_frames_in_parallel_and_publish_only_forward():
    inbox = LatestSlot()
    published, lock = [], threading.Lock()
    running, peak = [0], [0]

    def slow(item):
        with lock:
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.03 if item % 3 else 0.06)  # every third frame is slower: results overtake
        with lock:
            running[0] -= 1
        return item

    proc = Processor(inbox, slow, workers=2)
    proc.on_result = lambda: published.append(proc.outbox.peek()[1])
    proc.start()
    _feed(inbox, 60, 0.02)  # 50 fps in, one worker alone would manage ~25
    time.sleep(0.2)
    assert proc.stop(2.0)
    assert peak[0] == 2  # both workers were busy at once
    assert published == sorted(published) and len(set(published)) == len(published)  # never backwards
    assert len(published) > 35  # one worker: at most ~25 of the 60 (measured 40 with two)
    assert len(published) + proc.stale + inbox.dropped >= 55


class _RecordingSlot(LatestSlot):
    """An outbox that remembers every item published."""

    def __init__(self):
        super().__init__()
        self.items = []

    def put(self, item):
        self.items.append(item)
        super().put(item)


def test_work_after_publishing_does_not_hold_the_result_back():
    """``after`` runs in the worker once its result is out: a 40 ms after-step on every third
    item neither delays that item's result nor lets the next one overtake it (inside the
    item's own work it made every third result stale: ~10 of these 30)."""
    inbox = LatestSlot()
    after_on, lock = [], threading.Lock()
    proc = Processor(inbox, lambda i: time.sleep(0.02) or i, workers=2, name="stereorig-t")
    proc.outbox = out = _RecordingSlot()

    def after(item, behind):
        with lock:
            after_on.append((item, item in out.items, threading.current_thread().name))
        if item % 3 == 0:
            time.sleep(0.04)

    proc.after = after
    proc.start()
    _feed(inbox, 30, 0.035)
    time.sleep(0.2)
    assert proc.stop(2.0)
    assert proc.error == ""
    assert proc.stale <= 3  # scheduling hiccups on a busy machine, not every third one
    assert len(after_on) == len(out.items) + proc.stale >= 25  # every result, stale ones too
    assert all(was_out for item, was_out, _ in after_on if item in out.items)
    assert all(name.startswith("stereorig-t") for _, _, name in after_on)


def test_work_after_publishing_runs_for_a_stale_result_too():
    """A result that finished after a later one is dropped, but its after-work still runs (the
    Depth step's measurement of it may still be carried by later frames)."""
    inbox = LatestSlot()
    after_on = []
    started = threading.Event()

    def fn(item):
        if item == 0:
            started.set()
            time.sleep(0.3)  # the first item finishes after the second
        return item

    proc = Processor(inbox, fn, workers=2, after=lambda item, behind: after_on.append(item))
    proc.start()
    inbox.put(0)
    assert started.wait(5)
    inbox.put(1)
    deadline = time.monotonic() + 5
    while len(after_on) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.stop(2.0)
    assert proc.stale == 1 and proc.outbox.peek()[1] == 1
    assert sorted(after_on) == [0, 1]


def test_after_work_is_told_when_a_frame_waits():
    """``after(out, behind)``: *behind* is True when a frame came while every worker was busy
    and waits untaken, False when the inbox is empty or a worker is waiting for a frame."""
    inbox = LatestSlot()
    told = []

    def fn(item):
        if item == 0:
            inbox.put(1)  # arrives while the only worker is busy with 0
        return item

    def after(item, behind):
        told.append((item, behind))

    proc = Processor(inbox, fn, workers=1, after=after)
    inbox.put(0)
    assert proc.run_once() and proc.run_once()
    assert told == [(0, True), (1, False)]
    # a frame waiting while another worker waits for one is not behind: that one takes it now
    inbox.put(2)
    proc._idle = 1  # (a worker blocked in take(): the state the live loop's workers count)
    assert not proc._behind()
    proc._idle = 0
    assert proc._behind()


def test_one_worker_drops_instead_of_queueing():
    inbox = LatestSlot()
    seen = []
    proc = Processor(inbox, lambda i: seen.append(i) or time.sleep(0.05), workers=1).start()
    _feed(inbox, 40, 0.01)
    time.sleep(0.15)
    assert proc.stop(2.0)
    assert len(seen) < 20 and inbox.dropped > 20
    assert seen[-1] >= 38  # the newest frame is processed, not an old one


def test_reader_taps_see_every_frame_in_order():
    rig = SyntheticRig(width=160, height=120, fps=200, paced=False)
    reader = SourceReader(rig)
    got = []
    reader.add_tap(lambda f: got.append(f.index))
    reader.start()
    deadline = time.monotonic() + 10
    while len(got) < 30 and time.monotonic() < deadline:
        time.sleep(0.01)
    reader.remove_tap(got.append)  # not registered: ignored
    assert reader.stop(2.0)
    assert len(got) >= 30 and got == list(range(got[0], got[0] + len(got)))


def test_the_pipeline_is_safe_to_run_in_two_threads_at_once():
    rig = SyntheticRig(width=320, height=240, fps=30, paced=False)
    rig.open()
    frames = [rig.read() for _ in range(4)]
    pipe = DepthPipeline(rig.true_calibration(), preset("fast", num_disparities=32))
    serial = [pipe.process(f.left, f.right).disparity for f in frames]
    out: dict = {}

    def run(k):
        for _ in range(3):
            for i, f in enumerate(frames):
                if i % 2 == k:
                    out.setdefault(i, []).append(pipe.process(f.left, f.right).disparity)

    ts = [threading.Thread(target=run, args=(k,)) for k in (0, 1)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    for i, ds in out.items():
        for d in ds:
            np.testing.assert_array_equal(np.nan_to_num(d, nan=-1), np.nan_to_num(serial[i], nan=-1))
    pipe.set_params(preset("fast", num_disparities=48))  # a parameter change reaches every thread
    t = threading.Thread(target=lambda: out.__setitem__("after", pipe._matcher().params.num_disparities))
    t.start()
    t.join()
    assert out["after"] == 48


@pytest.mark.parametrize("workers", [1, 3])
def test_processor_stops_all_its_workers(workers):
    inbox = LatestSlot()
    proc = Processor(inbox, lambda i: i, workers=workers, name="stereorig-test").start()
    assert len([t for t in threading.enumerate() if t.name.startswith("stereorig-test")]) == workers
    assert proc.stop(2.0)
    assert not [t for t in threading.enumerate() if t.name.startswith("stereorig-test") and t.is_alive()]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread nice values are Linux's")
def test_workers_run_below_the_callers_priority_and_the_caller_keeps_its_own():
    inbox = LatestSlot()
    before = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    seen = []
    proc = Processor(
        inbox,
        lambda i: seen.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id())),
        workers=2,
        nice=5,
    ).start()
    for i in range(5):
        inbox.put(i)
        time.sleep(0.02)
    assert proc.stop(2.0)
    assert seen and set(seen) == {min(19, before + 5)}
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == before  # this thread untouched


def test_the_rate_is_counted_over_the_time_that_passed():
    m = RateMeter(window=2.0, now=0.0)
    # two workers of a slow matcher finish their first frames 6 ms apart, 0.6 s after the start:
    # that is not 166 fps (the Depth step's HUD said 163.6 while its status bar said 8.7)
    m.tick(0.600)
    m.tick(0.606)
    assert m.rate(0.61) == pytest.approx(2 / 0.61)
    for k in range(1, 20):  # then a pair every 0.6 s: 3.3 results a second
        m.tick(0.6 + 0.6 * k)
        m.tick(0.606 + 0.6 * k)
    assert 3.0 <= m.rate(12.01) <= 4.0  # 3, 4 or 3 pairs in the last 2 s: 10/3 on average
    assert 3.0 <= m.rate(11.9) <= 4.0
    assert m.rate(30.0) == 0.0  # the results stopped: the rate falls to 0, not the last value
    steady = RateMeter(window=2.0, now=0.0)
    for k in range(300):
        steady.tick(k / 30)
    assert steady.rate(10.0) == pytest.approx(30.0, rel=0.02)
    steady.reset(20.0)
    assert steady.rate(20.5) == 0.0


def test_shown_stats_count_skipped_source_frames_and_latency():
    st = ShownStats(window=2.0)
    assert st.summary()["skipped_pct"] is None
    # 30 fps source, every 4th frame never shown, 50 ms from grab to screen
    for i in range(60):
        if i % 4 != 3:
            st.shown(i, t_capture=i / 30, now=i / 30 + 0.05)
    s = st.summary()
    assert abs(s["skipped_pct"] - 25.0) < 2.5 and s["frames"] == 45  # frames 0..59 in the 2 s window
    assert abs(s["latency_ms_median"] - 50.0) < 1e-6 and abs(s["latency_ms_p95"] - 50.0) < 1e-6
    # older entries leave the window
    st.shown(200, t_capture=10.0, now=10.2)
    st.shown(201, t_capture=10.1, now=10.2)
    s = st.summary()
    assert s["skipped_pct"] == 0.0 and s["frames"] == 2 and abs(s["latency_ms_median"] - 200.0) < 1e-6
    assert s["measured_per_s"] is None  # no measurements given


def test_shown_stats_count_how_often_the_read_out_was_new():
    """Frames carry the latest measurement; the HUD says how often it was a new one."""
    st = ShownStats(window=2.0)
    for i in range(61):  # 30 frames a second, measured on every 12th: 2.5 a second
        st.shown(i, t_capture=i / 30, now=i / 30 + 0.05, measured=i - i % 12)
    assert st.summary()["measured_per_s"] == pytest.approx(2.5, abs=0.01)


def test_align_gauges_over_stills_are_the_median_of_the_pairs(shared):
    """A replay of the real 752x480 set: each still pair is analysed once and the gauges show
    the median over the pairs seen, not a value that jumps from pair to pair."""
    import numpy as np

    from stereorig.core.acquire.replay import ImageFolderSource
    from stereorig.core.calibrate.alignment import AlignAnalysis, analyse

    src = ImageFolderSource(str(shared / "rig-752x480-11x8"), None)
    src.open()
    job = AlignAnalysis()
    per_pair, shown = [], []
    for _ in range(12):
        f = src.read()
        res = job(f)
        per_pair.append(analyse(f.left, f.right).vertical_offset_px)
        shown.append(res.report.vertical_offset_px)
        assert res.stills >= 1
    valid = [v for v in per_pair if np.isfinite(v)]
    assert res.stills == len(valid)  # 12 different pairs, each once (the valid ones counted)
    assert shown[-1] == pytest.approx(float(np.median(valid)), abs=1e-9)
    # the shown value moves far less from frame to frame than the single pairs do
    assert np.ptp(shown[4:]) < 0.5 * np.ptp(valid)
    # a frame of a live camera (no pose) is analysed by itself
    from dataclasses import replace

    live = replace(f, pose=None)
    assert job(live).stills == 0
