"""The rig model without Qt: the state the workflow shares, its signals, and the synchronous
stepping mode in which frames are pulled on demand (no threads, no waiting)."""

import threading
import time

import pytest

from stereorig.core.acquire.factory import open_source, source_from_dict
from stereorig.core.acquire.frames import FrameSource, StereoFrame
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import parse_board_spec
from stereorig.core.calibrate.session import Session
from stereorig.core.depth.live import DepthJob
from stereorig.core.depth.matching import preset
from stereorig.core.depth.measure import roi_to_rectified
from stereorig.core.depth.pipeline import PipelineOptions
from stereorig.core.depth.rangecheck import RangeRecording, RangeRow
from stereorig.core.errors import SessionError, SourceError
from stereorig.core.rig import Rig

SPEC = "checkerboard:9x6:30"


def _session_with_pairs(folder, frames, n):
    s = Session.create(folder, parse_board_spec(SPEC))
    for f in frames[:n]:
        assert s.add_pair(f.left, f.right, check_quality=False).accepted
    return s


@pytest.fixture
def two_sessions(tmp_path, board_rig_frames):
    _, frames = board_rig_frames
    return (
        _session_with_pairs(tmp_path / "a", frames, 8).folder,
        _session_with_pairs(tmp_path / "b", frames[10:], 6).folder,
    )


def _record(rig):
    seen = []
    for name in rig.events.signals:
        getattr(rig.events, name).connect(lambda *a, name=name: seen.append((name, a)), check_nargs=False)
    return seen


def test_stepping_mode_runs_every_consumer_on_every_frame_in_the_callers_thread():
    rig = Rig(sync=True)
    seen = _record(rig)
    threads_before = threading.active_count()
    rig.open_source("synthetic:width=320,height=240")
    assert threading.active_count() == threads_before  # no reader, no workers
    where = []
    rig.start_consumer("a", lambda f: (where.append(threading.get_ident()), f.index)[1])
    rig.start_consumer("b", lambda f: -f.index)
    assert rig.step(5) == 5
    assert rig.consumer("a").outbox.peek()[1] == 4 and rig.consumer("b").outbox.peek()[1] == -4
    assert set(where) == {threading.get_ident()} and len(where) == 5
    assert [a for n, a in seen if n == "resultReady"] == [("a",), ("b",)] * 5
    # the synthetic rig brings its true calibration when there is none
    assert rig.calibration is not None and rig.geometry is not None
    assert ("sourceChanged", (rig.source.name,)) in seen
    rig.stop_consumer("b")
    rig.step()
    assert rig.consumer("b") is None and rig.consumer("a").outbox.peek()[1] == 5
    rig.shutdown()


def test_the_processing_rate_is_each_consumers_own():
    """The status bar's "processing" on the Depth step is the depth consumer's rate: the health
    check beside it answered every frame, and the fastest rate read 30 fps where depth made 22."""
    rig = Rig(sync=True)
    rig.open_source("synthetic:width=160,height=120,fps=1")  # no new frame between the lines below
    rig.start_consumer("fast", lambda f: f.index)
    rig.start_consumer("slow", lambda f: f.index)
    fast, slow = rig.consumer("fast"), rig.consumer("slow")
    now = time.monotonic()
    for p in (fast, slow):
        p.fps.reset(now - 1.0)
    for i in range(10):  # as if over the last second "fast" published 10 results a second, "slow" 2
        fast.fps.tick(now=now - 0.95 + 0.1 * i)
        if i % 5 == 0:
            slow.fps.tick(now=now - 0.95 + 0.1 * i)
    # read on the real clock a moment later (up to 0.8 s late on a busy machine: n / (1 s + delay))
    assert 5.5 < rig.processing_fps("fast") <= 10.0 and 1.1 < rig.processing_fps("slow") <= 2.0
    assert rig.processing_fps() == pytest.approx(rig.processing_fps("fast"), rel=0.05)  # the fastest
    assert rig.processing_fps("none") == 0.0
    rig.shutdown()


class Failing(FrameSource):
    kind = "fake"

    def __init__(self, fail_after: int):
        self.fail_after, self.n, self._open = fail_after, 0, False

    def open(self):
        self._open = True
        return self

    def read(self):
        import numpy as np

        self.n += 1
        if self.n > self.fail_after:
            raise SourceError("camera 1 was unplugged")
        img = np.zeros((24, 32, 3), np.uint8)
        return StereoFrame(img, img.copy(), 0.0, 0.0, self.n)

    def close(self):
        self._open = False

    @property
    def size(self):
        return (32, 24)

    @property
    def is_open(self):
        return self._open


def test_a_source_that_fails_is_reported_once_and_reconnect_starts_it_again():
    rig = Rig(sync=True)
    seen = _record(rig)
    src = Failing(fail_after=3)
    rig.set_source(src, {})
    assert rig.step(10) == 3 and "unplugged" in rig.error
    rig.poll()
    rig.poll()
    assert [a for n, a in seen if n == "sourceFailed"] == [("camera 1 was unplugged",)]
    src.fail_after = 100
    rig.reconnect()
    assert rig.step(2) == 2 and rig.error == ""


def test_exclusions_belong_to_their_session_and_are_remembered(two_sessions):
    a, b = two_sessions
    rig = Rig(sync=True)
    seen = _record(rig)
    rig.open_session(a)
    rig.exclude_pairs({3})
    assert rig.excluded == {3}
    rig.open_session(b)  # another session: nothing of the first one's exclusions
    assert rig.excluded == frozenset()
    assert [p.index not in rig.excluded for p in rig.session.observations().pairs].count(True) == 6
    again = Rig().open_session(a)  # a new program: the manifest kept it
    assert again.excluded == {3}
    rig.open_session(a)
    rig.bring_back_excluded()
    assert rig.excluded == frozenset() and Session.open(a).excluded == set()
    with pytest.raises(SessionError, match="no pair 99"):
        rig.exclude_pairs({99})
    assert [n for n, _ in seen].count("sessionChanged") == 3
    assert [n for n, _ in seen].count("pairsChanged") == 2


def test_deleting_an_excluded_pair_forgets_its_exclusion(two_sessions):
    a, _ = two_sessions
    rig = Rig(sync=True)
    rig.open_session(a)
    rig.exclude_pairs({2, 5})
    rig.delete_pair(2)
    assert Session.open(a).excluded == {5}


def test_choosing_a_folder_switches_the_session_at_once(two_sessions, tmp_path):
    a, _ = two_sessions
    rig = Rig(sync=True)
    board = parse_board_spec(SPEC)
    s = rig.use_session_folder(a, board)
    assert rig.session is s and len(s.pairs) == 8
    new = rig.use_session_folder(tmp_path / "new", board)
    assert rig.session is new and new.pairs == [] and not (tmp_path / "new").exists()  # nothing written yet
    assert rig.use_session_folder(tmp_path / "new", board) is new  # the same folder: the same session
    # a folder holding a session opens with its own board; that session's pairs keep their board
    other = parse_board_spec("checkerboard:7x5:30")
    assert rig.use_session_folder(a, other).board == board
    with pytest.raises(SessionError, match="already holds a session"):
        rig.use_session_folder(a, other)


def test_a_kept_pair_reaches_the_session_on_disk_and_is_announced(tmp_path, board_rig_frames):
    _, frames = board_rig_frames
    rig = Rig(sync=True)
    seen = _record(rig)
    rig.use_session_folder(tmp_path / "s", parse_board_spec(SPEC))
    res = rig.add_pair(frames[0].left, frames[0].right, check_quality=False)
    assert res.accepted and len(Session.open(tmp_path / "s").pairs) == 1
    assert [n for n, _ in seen].count("pairsChanged") == 1


def test_the_misalignment_is_one_value_for_the_source_and_its_saved_spec():
    rig = Rig(sync=True)
    seen = _record(rig)
    spec = {"kind": "synthetic", "width": 320, "height": 240, "fps": 30, "seed": 0, "baseline_mm": 80}
    rig.set_source(source_from_dict(spec), dict(spec))
    rig.set_misalignment(roll_deg=1.5)
    rig.step()
    assert rig.synthetic.config.roll_deg == 1.5 and rig.source_spec["misalignment"]["roll_deg"] == 1.5
    rig.set_misalignment(roll_deg=0.0, pitch_deg=0.4)  # edited elsewhere: the old roll must not return
    spec2 = dict(spec, misalignment=dict(rig.misalignment))
    rig.set_source(source_from_dict(spec2), spec2)
    rig.step()
    assert (rig.synthetic.config.roll_deg, rig.synthetic.config.pitch_deg) == (0.0, 0.4)
    assert [a[0]["roll_deg"] for n, a in seen if n == "syntheticChanged"] == [1.5, 0.0]
    # a spec string's misalignment becomes the rig's
    rig.set_source(open_source("synthetic:width=320,height=240,roll=0.7"))
    assert rig.misalignment["roll_deg"] == 0.7 and rig.misalignment["pitch_deg"] == 0.0
    with pytest.raises(ValueError):
        rig.set_misalignment(yaw=1)


def test_a_synthetic_rigs_truth_follows_its_cameras_but_never_replaces_the_technicians():
    from stereorig.core.rig import TRUE_CALIBRATION

    rig = Rig(sync=True)
    spec = {"kind": "synthetic", "width": 320, "height": 240, "fps": 30, "seed": 0, "baseline_mm": 80}
    rig.set_source(source_from_dict(spec), dict(spec))
    first = rig.calibration
    assert rig.calibration_origin == TRUE_CALIBRATION and not first.fisheye
    # a simulated knock, then the same cameras applied again: the truth stays the unknocked one
    rig.set_misalignment(pitch_deg=0.3)
    spec2 = dict(spec, misalignment=dict(rig.misalignment), profile="ideal")
    rig.set_source(source_from_dict(spec2), spec2)
    assert rig.calibration is first
    # other lenses: the new rig's truth, before its first frame is processed
    spec3 = dict(spec2, lens="fisheye")
    rig.set_source(source_from_dict(spec3), spec3)
    assert rig.calibration.fisheye and rig.calibration_origin == TRUE_CALIBRATION
    # a calibration the technician solved or loaded is never replaced by a truth
    mine = first
    rig.set_calibration(mine, origin="solved in this session")
    rig.set_source(source_from_dict(spec), dict(spec))
    assert rig.calibration is mine


def test_range_rows_at_the_same_distance_replace_each_other():
    rig = Rig(sync=True)
    rows = [RangeRow(1.0 + 0.2 * i, 1.0 + 0.2 * i, 1.0, 0.001, 3) for i in range(16)]
    assert rig.add_range_rows(rows) == (16, 0)
    assert rig.add_range_rows(rows) == (0, 16)  # a second Auto run: replaced, not 32 rows
    assert len(rig.range_rows) == 16
    assert rig.add_range_rows([RangeRow(5.0, 5.1, 1.0, 0.01, 3)]) == (1, 0)
    rig.delete_range_rows({0, 16})
    assert [r.real_m for r in rig.range_rows][:2] == pytest.approx([1.2, 1.4]) and len(rig.range_rows) == 15


def test_the_matcher_is_one_value_announced_once_per_change():
    rig = Rig(sync=True)
    seen = _record(rig)
    rig.set_matcher(preset("fast", num_disparities=32))
    rig.set_matcher(preset("fast", num_disparities=32))
    assert [n for n, _ in seen].count("matcherChanged") == 1 and rig.matcher.num_disparities == 32


def test_live_depth_in_stepping_mode_measures_the_target_exactly():
    """The Depth step's consumer on the rig, frame by frame: the box reads the target."""
    rig = Rig(sync=True)
    src = SyntheticRig(width=640, height=480, paced=False)
    rig.set_source(src)
    src.set_target(2000.0)
    job = DepthJob(preset("balanced"), PipelineOptions(make_cloud=False))
    job.set_calibration(rig.calibration)
    job.set_roi(roi_to_rectified(rig.calibration, rig.geometry, src.target_roi()))
    rig.start_consumer("depth", job)
    rec = RangeRecording(2.0, 3, since=0.0, roi=job.roi)
    for _ in range(3):
        rig.step()
        item = rig.consumer("depth").outbox.peek()[1]
        assert rec.offer(item.box, item.t_capture, item.roi)
    assert rec.done
    row = rec.row()
    assert row.frames == 3 and row.measured_m == pytest.approx(2.0, rel=0.005)
    # moving the box restarts the count; a box without disparity fails with a sentence
    rec2 = RangeRecording(2.0, 3, since=0.0, roi=(0, 100, 16, 16))
    for _ in range(10):
        rec2.offer(None, 1.0, (0, 100, 16, 16))
    assert "nothing recorded" in rec2.failed
    rig.set_calibration(None)
    job.set_calibration(None)
    rig.step()
    assert "no calibration" in rig.consumer("depth").error
    rig.shutdown()


class Stalls(Failing):
    """Delivers frames until told to hold them back (a camera that stops sending)."""

    def __init__(self):
        super().__init__(fail_after=10**9)
        self.go = threading.Event()
        self.go.set()

    def read(self):
        self.go.wait()
        return super().read()

    def close(self):
        self.go.set()
        super().close()

    @property
    def fps(self):
        return 30.0


def test_a_stalled_source_is_reported_after_the_limit_and_its_recovery_announced():
    import time

    rig = Rig()
    seen = _record(rig)
    src = Stalls()
    rig.set_source(src, {})
    deadline = time.monotonic() + 10
    while src.n < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    src.go.clear()
    time.sleep(0.1)  # the reader is now blocked in read()
    rig.reader.state.last_frame_t = time.monotonic() - 0.5 * rig.STALL_S
    rig.poll()
    assert not [n for n, _ in seen if n == "sourceFailed"]
    rig.reader.state.last_frame_t = time.monotonic() - rig.STALL_S - 0.05  # past the limit
    rig.poll()
    rig.poll()
    rig.reader.state.last_frame_t = time.monotonic() - rig.STALL_S - 0.5  # the same stall, longer
    rig.poll()  # its message said 0.9, 1.0, 1.1 s … and came once per new figure (9 in 7 s)
    failed = [a[0] for n, a in seen if n == "sourceFailed"]
    assert len(failed) == 1 and failed[0].startswith("no frame from fake")
    src.go.set()
    while rig.reader.stalled_for() > 0.2 and time.monotonic() < deadline:
        time.sleep(0.01)
    rig.poll()
    assert [n for n, _ in seen].count("sourceRecovered") == 1
    assert rig.shutdown()


def test_a_slow_synthetic_render_is_not_a_camera_that_stopped():
    """A busy machine renders the synthetic rig at 3.5 fps with a board in view: that is no
    camera to reconnect (Capture said "is the camera still connected?" for 10 s)."""
    import time

    rig = Rig()
    seen = _record(rig)
    rig.open_source("synthetic:width=160,height=120,fps=1")  # no new frame between the lines below
    deadline = time.monotonic() + 10
    while rig.latest() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    rig.reader.state.last_frame_t = time.monotonic() - 3 * rig.STALL_S  # 2.4 s without a render
    rig.poll()
    assert not [n for n, _ in seen if n == "sourceFailed"]
    rig.reader.state.last_frame_t = time.monotonic() - rig.RENDER_STALL_S - 0.1
    rig.poll()
    failed = [a[0] for n, a in seen if n == "sourceFailed"]
    assert len(failed) == 1 and "too busy to render" in failed[0], failed
    assert rig.shutdown()


def test_a_pipeline_built_for_an_old_calibration_is_never_kept(monkeypatch, synthetic_calibration):
    """The Range check once stored a pipeline from a worker while the GUI thread cleared it: a
    pipeline finished after the calibration changed must not become the current one."""
    import stereorig.core.depth.live as live

    rig, _, res = synthetic_calibration
    old, new = rig.true_calibration(), res.calibration
    started, release = threading.Event(), threading.Event()
    real = live.DepthPipeline

    def slow(calib, *a, **k):
        if calib is old:
            started.set()
            release.wait(10)
        return real(calib, *a, **k)

    monkeypatch.setattr(live, "DepthPipeline", slow)
    job = DepthJob(preset("fast"), PipelineOptions(make_cloud=False))
    job.set_calibration(old)
    built = []
    t = threading.Thread(target=lambda: built.append(job.pipeline()))
    t.start()
    assert started.wait(10)
    job.set_calibration(new)  # the GUI thread: another calibration while the worker builds
    release.set()
    t.join(10)
    assert built[0].calib is old  # that frame used the pipeline it asked for
    assert job.pipeline().calib is new  # but it was not kept


def _clocked_job(n: int, make_cloud: bool):
    """*n* frames of a small synthetic rig, a settable clock ([seconds]) and a DepthJob on it
    with a box set."""
    src = SyntheticRig(width=320, height=240, paced=False)
    src.open()
    frames = [src.read() for _ in range(n)]
    clock = [0.0]
    job = DepthJob(
        preset("fast", num_disparities=32), PipelineOptions(make_cloud=make_cloud), clock=lambda: clock[0]
    )
    job.set_calibration(src.true_calibration())
    job.set_roi((140, 100, 40, 30))
    return frames, clock, job


def test_the_depth_job_builds_clouds_and_measures_only_at_the_rates_asked_for():
    """The Depth step's 3D view takes 10 clouds a second and the box is read 10 times a second:
    the job makes them for those frames only; the others carry the latest measurement. The
    periodic measurement of an unchanged box is made once its frame is out (after_publish), and
    a moved box is measured on the very next frame itself."""
    frames, clock, job = _clocked_job(6, make_cloud=True)
    every = [job(f) for f in frames[:2]]  # by default: every frame, as the options say
    assert all(d.result.cloud is not None and d.measured_index == d.result.index for d in every)
    job.set_cloud_rate(10)
    job.set_measure_rate(10)
    job.shares["measure"] = 1.0  # the rate alone decides here (the budget: the next test)
    out = []
    for f, t in zip(frames, (0.0, 0.03, 0.06, 0.1, 0.13, 0.2)):
        clock[0] = t
        out.append(job.run(f))  # the frame, then what the live loop does once it is out
    assert [d.result.cloud is not None for d in out] == [True, False, False, True, False, True]
    # the first measurement is the frame's own; the refreshes at 0.1 and 0.2 s are made after
    # their frames are out, and the frames that follow carry them
    assert [d.measure_after is not None for d in out] == [False, False, False, True, False, True]
    assert [d.measured_index for d in out] == [out[i].result.index for i in (0, 0, 0, 0, 3, 3)]
    carried = out[1]
    assert carried.box is out[0].box and carried.measured_index == out[0].result.index
    assert carried.result.index == frames[1].index and carried.result.disparity is not out[0].result.disparity
    assert out[4].box is not out[0].box  # frame 3's own measurement, made after it was out
    clock[0] = 0.205
    assert job(frames[1]).measured_index == out[5].result.index
    clock[0] = 0.21  # not due, but the box moved: measured now, on this frame
    job.set_roi((100, 100, 40, 30))
    moved = job(frames[0])
    assert moved.measured_index == moved.result.index and moved.roi == (100, 100, 40, 30)
    assert moved.result.cloud is None
    job.set_cloud_rate(0)  # the 3D view hidden: no cloud at all
    clock[0] = 5.0
    assert job(frames[1]).result.cloud is None


def test_the_periodic_measurement_and_probe_keep_within_their_share_of_a_core():
    """At 1280x720 a box costs ~22 ms and a range probe 19-29 ms: at 10 and 7.5 a second they
    took a third of a core and the frames around them were dropped. Each now runs at most as
    often as its share of one core allows (its latest cost over the share)."""
    frames, clock, job = _clocked_job(3, make_cloud=False)
    job.set_measure_rate(10)
    job.shares.update(measure=0.001, probe=0.001)  # a tiny share: the budget, not the rate, decides
    first = job.run(frames[0])
    cost = job.costs_ms
    assert cost["measure"] > 0 and cost["probe"] > 0  # both measured (the first frame is probed)
    period_m, period_p = cost["measure"] / 1e3 / 0.001, cost["probe"] / 1e3 / 0.001  # seconds
    assert min(period_m, period_p) > 0.5  # a few ms over 0.1 %: seconds
    seen = []
    for i in range(1, 12):  # 10 frames a second, well before either is due again
        clock[0] = i * 0.1
        if clock[0] >= min(period_m, period_p) * 0.9:
            break
        d = job.run(frames[i % 3])
        seen.append((d.measured_index, d.probe_after, d.measure_after))
    assert seen and all(m == first.result.index and p is None and a is None for m, p, a in seen)
    clock[0] = period_m + 0.01  # due again once its period has passed
    assert job(frames[1]).measure_after is not None


def test_the_periodic_work_gives_way_while_frames_wait_but_still_runs():
    """When the workers are behind (a frame waits that none has taken), the box's refresh and
    the routine range probe wait for a later frame instead of holding that one up; each still
    runs once every GIVE_WAY_S, and at its own rate when no frame waits."""
    from stereorig.core.depth.live import GIVE_WAY_S, PROBE_EVERY

    frames, clock, job = _clocked_job(3, make_cloud=False)
    job.set_measure_rate(10)
    job.shares.update(measure=1.0, probe=1.0)  # the rates decide, not the CPU budgets
    first = job.run(frames[0])  # measured on its frame, probed after it
    assert first.probe_after is not None
    runs, due = [], []
    for i in range(1, 11):  # a frame every 0.1 s, each published with the next one waiting
        clock[0] = round(0.1 * i, 3)
        before = dict(job.runs)
        d = job(frames[i % 3])
        due.append((d.measure_after is not None, d.probe_after is not None))
        job.after_publish(d, behind=True)
        runs.append({k: job.runs[k] - before[k] for k in before})
    measured_at = [0.1 * (i + 1) for i, r in enumerate(runs) if r["measure"]]
    probed_at = [0.1 * (i + 1) for i, r in enumerate(runs) if r["probe"]]
    # due on every frame (each gave way and stayed due), made once every GIVE_WAY_S
    assert all(m for m, _ in due) and all(p for _, p in due[PROBE_EVERY - 1 :])
    assert measured_at == pytest.approx([0.4, 0.8]) and probed_at == pytest.approx([1.0])
    assert GIVE_WAY_S["measure"] == 0.4 and GIVE_WAY_S["probe"] == 1.0
    assert job.given_way["measure"] == 8
    # no frame waiting: the box is refreshed at its rate again, after each frame
    t0 = clock[0] + 0.1
    made = 0
    for i in range(3):
        clock[0] = t0 + 0.1 * i
        before = job.runs["measure"]
        job.after_publish(job(frames[i]), behind=False)
        made += job.runs["measure"] - before
    assert made == 3


def test_the_live_loop_refreshes_the_box_after_its_frame_even_when_the_source_starts_again():
    """The rig's consumer calls the Depth step's after-work (FrameDrawing -> DepthJob): the box
    is refreshed at the measure rate on the frames that follow. A source opened again counts its
    frames from 0; the refresh is ordered by the job's own calls, so it is not taken for an old
    one (the read-out froze on the first source's last measurement)."""
    from stereorig.core.depth.display import FrameDrawing

    rig = Rig(sync=True)
    rig.open_source("synthetic:width=320,height=240,paced=false")
    clock = [0.0]
    job = DepthJob(
        preset("fast", num_disparities=32), PipelineOptions(make_cloud=False), clock=lambda: clock[0]
    )
    job.set_calibration(rig.calibration)
    job.set_roi((140, 100, 40, 30))
    job.set_measure_rate(10)
    job.shares["measure"] = 1.0  # the rate decides (10 a second), not the CPU budget
    rig.start_consumer("depth", FrameDrawing(job))
    proc = rig.consumer("depth")
    assert proc.after is not None  # the rig hands the consumer's after-work to its Processor

    def measured_on(t: float) -> int:
        clock[0] = t
        rig.step()
        d = proc.outbox.peek()[1]
        return d.measured_index, d.result.index

    rig.source.seek(500)
    m0, i0 = measured_on(0.0)
    assert m0 == i0  # the first measurement: the frame's own
    measured_on(0.2)  # due: made after this frame is out
    m, i = measured_on(0.21)
    assert m == i - 1 and m > m0  # the next frame carries the refresh
    rig.source.open()  # the source starts again: its frames count from 0
    for k in range(3):
        measured_on(0.4 + 0.2 * k)
    m, i = measured_on(1.01)
    assert i < 10 and m == i - 1, (m, i)  # refreshed, not stuck at the first source's ~502
    rig.shutdown()


def test_a_calibration_of_another_size_is_refused_naming_both_sizes():
    """The Depth step said only "another image size"; it names both, and what to do."""
    from stereorig.core.errors import StereorigError

    calib = SyntheticRig(width=640, height=480).true_calibration()
    job = DepthJob(preset("fast"), PipelineOptions(make_cloud=False))
    job.set_calibration(calib)
    frame = SyntheticRig(width=320, height=240).read()
    with pytest.raises(StereorigError, match="for 640x480 images and the source delivers 320x240"):
        job(frame)
