"""Builds tests/corpus/files/: broken inputs for every file stereorig reads. Run from the repo:
    python tests/corpus/build_corpus.py
The files are committed; the 50 MB calibration is made by the test itself."""

import json
import shutil
import struct
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.io import save_calibration, save_ros

OUT = Path(__file__).parent / "files"


def main():
    if OUT.exists():
        shutil.rmtree(OUT)
    for d in ("calib", "ros", "images", "sessions", "clouds"):
        (OUT / d).mkdir(parents=True)
    rig = SyntheticRig(width=320, height=240)
    calib = rig.true_calibration()
    from stereorig.core.rectification import stereo_rectify

    geom = stereo_rectify(calib)
    good = save_calibration(OUT / "calib" / "good.yaml", calib).read_text()
    c = OUT / "calib"
    (c / "truncated.yaml").write_text(good[: len(good) // 2])
    (c / "empty.yaml").write_text("")
    (c / "garbage.yaml").write_bytes(bytes(np.random.default_rng(1).integers(0, 256, 4096, dtype=np.uint8)))
    (c / "missing-T.yaml").write_text(good.replace("\nT: ", "\nT_old: "))
    (c / "wrong-shape.yaml").write_text(
        good.replace(
            "M1: !!opencv-matrix\n   rows: 3\n   cols: 3", "M1: !!opencv-matrix\n   rows: 1\n   cols: 9"
        ).replace(
            "D1: !!opencv-matrix\n   rows: 1\n   cols: 5", "D1: !!opencv-matrix\n   rows: 1\n   cols: 5"
        )
    )
    fs = cv2.FileStorage(good, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    fx = fs.getNode("M1").mat()[0, 0]
    fs.release()

    def with_matrix(name, key, value):
        from dataclasses import replace

        cc = calib
        if key == "M1":
            cc = replace(calib, left=replace(calib.left, K=value))
        elif key == "R":
            cc = replace(calib, R=value)
        elif key == "T":
            cc = replace(calib, T=value)
        elif key == "D1":
            cc = replace(calib, left=replace(calib.left, D=value))
        save_calibration(c / name, cc, geom)  # the good rectification: save does not validate

    K = calib.left.K.copy()
    K[0, 0] = 0
    with_matrix("zero-focal.yaml", "M1", K)
    K = calib.left.K.copy()
    K[0, 0] = -fx
    with_matrix("negative-focal.yaml", "M1", K)
    K = calib.left.K.copy()
    K[0, 2] = 5000
    with_matrix("principal-point-outside.yaml", "M1", K)
    with_matrix("not-a-rotation.yaml", "R", calib.R * 2.0)
    with_matrix("wrong-distortion-count.yaml", "D1", np.zeros((1, 3)))
    # finite but absurd (found by the property test): rectifies to inf
    with_matrix("absurd-distortion.yaml", "D1", np.array([[-0.11, 0.08, 6e-4, -1.154e18, 0.0]]))
    (c / "nan.yaml").write_text(
        good.replace(
            "data: [ " + good.split("M1: !!opencv-matrix")[1].split("data: [ ")[1].split(",")[0],
            "data: [ .Nan",
            1,
        )
    )
    (c / "inf-baseline.yaml").write_text(
        good.replace("T: !!opencv-matrix", "T: !!opencv-matrix", 1).replace(
            good.split("\nT: !!opencv-matrix")[1].split("data: [ ")[1].split(",")[0], ".Inf", 1
        )
    )
    (c / "alias-bomb.yaml").write_text(
        "%YAML:1.0\n---\na: &a [1, 1, 1, 1, 1, 1, 1, 1]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a]\n"
        "c: &c [*b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c]\n"
        "M1: [*d, *d, *d, *d, *d, *d, *d, *d]\n"
    )
    (c / "truncated.xml").write_text(save_calibration(OUT / "calib" / "good.xml", calib).read_text()[:900])
    (OUT / "calib" / "good.xml").unlink()
    # ROS camera_info
    r = OUT / "ros"
    for name in ("good", "missing-projection", "mismatched-size", "not-yaml", "alias-bomb", "positive-tx"):
        (r / name).mkdir()
        save_ros(
            r / name,
            calib,
            __import__("stereorig.core.rectification", fromlist=["x"]).stereo_rectify(calib),
        )
    t = (r / "missing-projection" / "right.yaml").read_text()
    (r / "missing-projection" / "right.yaml").write_text(t.split("projection_matrix")[0])
    t = (r / "mismatched-size" / "right.yaml").read_text()
    (r / "mismatched-size" / "right.yaml").write_text(t.replace("image_width: 320", "image_width: 640"))
    (r / "not-yaml" / "left.yaml").write_text("image_width: [320\n  camera_matrix: {{{\n")
    (r / "alias-bomb" / "left.yaml").write_text(
        "a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
        "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nimage_width: *c\n"
    )
    t = (r / "positive-tx" / "right.yaml").read_text()
    import yaml

    d = yaml.safe_load(t)
    d["projection_matrix"]["data"][3] = abs(d["projection_matrix"]["data"][3])
    (r / "positive-tx" / "right.yaml").write_text(yaml.safe_dump(d, sort_keys=False))
    # images
    im = OUT / "images"
    f = rig.read()
    ok, png = cv2.imencode(".png", f.left)
    ok, jpg = cv2.imencode(".jpg", f.left)
    (im / "zero-bytes.png").write_bytes(b"")
    (im / "truncated.png").write_bytes(png.tobytes()[: len(png) // 3])
    (im / "truncated.jpg").write_bytes(jpg.tobytes()[:200])
    (im / "text-as-image.png").write_text("this is not an image\n" * 10)
    cv2.imwrite(str(im / "sixteen-bit.png"), (f.left[..., 0].astype(np.uint16) * 257))
    cv2.imwrite(str(im / "rgba.png"), cv2.cvtColor(f.left, cv2.COLOR_BGR2BGRA))
    for name in ("unequal", "sizes"):
        (im / name / "left").mkdir(parents=True)
        (im / name / "right").mkdir(parents=True)
    for i in range(3):
        cv2.imwrite(str(im / "unequal" / "left" / f"{i}.png"), f.left)
        if i < 2:
            cv2.imwrite(str(im / "unequal" / "right" / f"{i}.png"), f.right)
        cv2.imwrite(str(im / "sizes" / "left" / f"{i}.png"), f.left)
        cv2.imwrite(str(im / "sizes" / "right" / f"{i}.png"), cv2.resize(f.right, (160, 120)))
    # sessions
    s = OUT / "sessions"
    base = {
        "version": 1,
        "generator": "stereorig",
        "board": "checkerboard:9x6:30",
        "image_size": [320, 240],
        "source": "",
        "pairs": [],
    }
    pair = {
        "index": 1,
        "left": "left/01.png",
        "right": "right/01.png",
        "timestamp": 0,
        "ids": [0, 1, 2, 3, 4, 5],
        "corners_left": [[10, 10]] * 6,
        "corners_right": [[9, 10]] * 6,
        "params": [0, 0, 0, 0],
    }
    cases = {
        "truncated": json.dumps({**base, "pairs": [pair]})[:60],
        "outside-folder": json.dumps({**base, "pairs": [{**pair, "left": "../../etc/passwd"}]}),
        "absolute-path": json.dumps({**base, "pairs": [{**pair, "right": "/etc/passwd"}]}),
        "duplicate-entries": json.dumps({**base, "pairs": [pair, pair]}),
        "unknown-version": json.dumps({**base, "version": 7}),
        "corners-not-board": json.dumps({**base, "pairs": [{**pair, "ids": [0, 1, 2, 3, 4, 999]}]}),
        "not-an-object": "[1, 2, 3]",
    }
    for name, text in cases.items():
        (s / name).mkdir()
        (s / name / "session.json").write_text(text)
    # clouds and PFM
    cl = OUT / "clouds"
    (cl / "ply-wrong-count.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n"
        b"property float y\nproperty float z\nend_header\n" + b"\x00" * 120
    )
    (cl / "ply-negative-count.ply").write_bytes(
        b"ply\nformat ascii 1.0\nelement vertex -5\nproperty float x\nend_header\n"
    )
    (cl / "ply-garbage-header.ply").write_bytes(b"ply\nformat nonsense 9\nend_header\n")
    (cl / "pfm-negative-size.pfm").write_bytes(b"Pf\n-3 5\n-1\n" + b"\x00" * 60)
    (cl / "pfm-short.pfm").write_bytes(b"Pf\n100 100\n-1\n" + b"\x00" * 400)
    (cl / "pfm-zero-scale.pfm").write_bytes(b"Pf\n2 2\n0\n" + b"\x00" * 16)
    (cl / "pfm-huge.pfm").write_bytes(b"Pf\n99999 99999\n-1\n" + struct.pack("<f", 1.0) * 4)
    (cl / "pcd-short.pcd").write_bytes(
        b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
        b"WIDTH 50\nHEIGHT 1\nPOINTS 50\nDATA binary\n" + b"\x00" * 24
    )
    (cl / "pcd-no-data.pcd").write_bytes(b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nPOINTS 3\n")
    print("corpus:", sum(1 for p in OUT.rglob("*") if p.is_file()), "files")


if __name__ == "__main__":
    main()
