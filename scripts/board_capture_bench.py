"""Timed-capture keep rate, corners per view and stereo RMS for the checkerboard and the ChArUco
board on the synthetic rig (docs/boards.md, *Timed capture*).

    .venv/bin/python scripts/board_capture_bench.py new|old webcam|ideal|fisheye [SHOTS]

"old" replaces the ChArUco detection by the one before issue 25 §5 (OpenCV's CharucoDetector with
its defaults, live frames shrunk to 480 px) to measure the "before" rows."""

import sys
import tempfile
import time

import cv2
import numpy as np

import stereorig.core.calibrate.boards.detection as D
from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.calibrate.boards import detect, parse_board_spec
from stereorig.core.calibrate.calibration import calibrate
from stereorig.core.calibrate.session import Session
from stereorig.core.jobs import run_job

mode = sys.argv[1]
prof = sys.argv[2]
shots = int(sys.argv[3])
if mode == "old":

    def old(gray, spec, fast):
        det = cv2.aruco.CharucoDetector(spec.charuco_board())
        scale = min(1.0, 480.0 / gray.shape[1]) if fast else 1.0
        img = gray if scale == 1.0 else cv2.resize(gray, None, fx=scale, fy=scale)
        corners, ids, _, _ = det.detectBoard(img)
        if ids is None or len(ids) < 6:
            return D.Detection(False, reason="board not found (fewer than 6 ChArUco corners)")
        c = corners.reshape(-1, 2).astype(np.float32)
        if scale != 1.0:
            c = ((c + 0.5) / scale - 0.5).astype(np.float32)
        return D.Detection(True, c, ids.reshape(-1).astype(np.int32))

    D._detect_charuco = old
for spec_s in ["checkerboard:9x6:25", "charuco:9x6:25:18:DICT_5X5_100"]:
    spec = parse_board_spec(spec_s)
    rig = SyntheticRig(
        board=spec_s,
        seed=0,
        profile="ideal" if prof == "ideal" else "webcam",
        lens="fisheye" if prof == "fisheye" else "pinhole",
    )
    s = Session.create(tempfile.mkdtemp(), spec)
    reasons, live, t0 = {}, [], time.time()
    for k in range(shots):
        rig.seek(k * 30 + 14)
        f0 = rig.read()
        f = rig.read()
        d = detect(f0.left, spec, fast=True)
        live.append(len(d) if d.found else 0)
        whole = d.found and (spec.kind == "checkerboard" or len(d) == spec.corner_count)
        r = s.add_pair(f.left, f.right, prev_left_corners=d.corners if whole else None)
        if not r.accepted:
            reasons[r.reason] = reasons.get(r.reason, 0) + 1
    dt = time.time() - t0
    obs = s.observations()
    try:
        rms = f"{run_job(calibrate(obs)).calibration.rms:.4f}"
    except Exception as e:
        rms = str(e)[:80]
    cov = {k: round(v, 2) for k, v in s.coverage().items()}
    stored = np.mean([len(p.ids) for p in s.pairs])
    print(
        f"{mode} {prof} {spec_s}: kept {len(s.pairs)}/{shots} ({dt / shots * 1000:.0f} ms/shot) "
        f"live corners/view {np.mean(live):.1f} stored corners/pair {stored:.1f} cov {cov} rms {rms}"
    )
    print("   rejected:", reasons)
