"""The calibration report PDF: one file with everything a technician files or sends."""

import base64
import re
import zlib

from stereorig.core.calibrate.calibration import verdict
from stereorig.core.calibrate.report import depth_sigma_rows, parameter_rows, write_report_pdf
from stereorig.core.depth.rangecheck import RangeRow


def pdf_text(data: bytes) -> str:
    """The text drawn on the pages (reportlab's compressed content streams, decoded)."""
    out = []
    for m in re.finditer(rb"stream\r?\n(.*?)endstream", data, re.S):
        raw = m.group(1).strip()
        if raw.endswith(b"~>"):  # reportlab: ASCII85 over Flate
            raw = zlib.decompress(base64.a85decode(raw[:-2]))
        for t in re.findall(rb"\((.*?)\) Tj", raw):
            out.append(t.decode("latin-1").replace("\\(", "(").replace("\\)", ")").replace("\\\\", "\\"))
    return "\n".join(out)


def test_the_report_holds_what_a_technician_files(synthetic_calibration, tmp_path):
    rig, obs, res = synthetic_calibration
    v = verdict(res, {"x": 0.9, "y": 0.8, "size": 0.5, "skew": 0.4})
    rows = [RangeRow(1.0, 1.002, 1.0, 0.001, 3), RangeRow(2.0, 1.996, 1.0, 0.003, 3)]
    path = write_report_pdf(tmp_path / "r.pdf", res, v, "synthetic rig 640x480", (3, 7), rows, {"x": 0.9})
    data = path.read_bytes()
    assert data.startswith(b"%PDF") and data.count(b"/Type /Page") - data.count(b"/Type /Pages") == 2
    text = pdf_text(data)
    c = res.calibration
    for needle in (
        "Stereo calibration report",
        "source: synthetic rig 640x480",
        "board: checkerboard:9x6:30",
        f"used ({len(c.pairs_used)})",
        "excluded by the technician (2): 3, 7",
        v.grade.upper(),
        f"stereo RMS {c.rms:.3f} px",
        f"baseline {c.baseline_mm:.3f} mm",
        "reprojection error per pair",
        "residuals",
        "Parameters",
        "Rectification check",
        "Depth uncertainty",
        "Range check",
        "+0.200",  # the 1.0 m row's error in %
        # the bow solved with the cameras, in words (board_warp.advice)
        f"board bow {max(map(abs, c.board_warp_mm)):.2f} mm"
        if c.board_warp_mm is not None
        else "board taken as flat",
    ):
        assert needle in text, needle
    for r in obs.rejected:  # every pair left out, with its reason
        assert f"left out: pair {r.index}" in text
    for _name, value, _ in parameter_rows(c):
        assert value in text
    for i in c.pairs_used:
        assert re.search(rf"(^|\s){i}:\s", text)  # the rectification check per pair
    # σZ = Z² σd / (f B) at 2 m: the value printed
    z, s1, s2 = depth_sigma_rows(c)[3]
    assert z == 2.0 and f"{s2:.1f}" in text
    assert abs(s2 - 4e6 * 0.25 / (c.left.fx * c.baseline_mm)) < 1e-9
