"""The calibration report: one PDF a technician can file or send (reportlab, already used for
printable boards). Page 1: the rig, the board, the verdict with the reasons that decided it,
the headline figures, the per-pair error chart and the residuals; page 2: every parameter
with its standard deviation, the rectification check per pair, the depth-uncertainty curve
and, when there is one, the range-check table."""

from __future__ import annotations

import datetime as dt
import io
from pathlib import Path

import numpy as np

from stereorig.core.atomic import atomic_write_bytes

SIGMA_D_PX = (0.1, 0.25)  # disparity σ of the σZ curves: a refined box, and SGBM's per pixel


def bow_line(c) -> str:
    """The board's bow as the solve found it (or that it was taken flat)."""
    from stereorig.core.calibrate.board_warp import advice

    if c.board_warp_mm is None:
        return "board taken as flat (bow not solved)"
    std = (c.std.get("board.kx_mm", float("nan")), c.std.get("board.ky_mm", float("nan")))
    return advice(c.board_warp_mm, std)


def parameter_rows(calib) -> list[tuple[str, str, str]]:
    """(name, value, standard deviation) of every calibrated parameter, as the Calibrate step's
    table and the report list them."""
    std = calib.std or {}

    def s(key, fmt="{:.3f}"):
        return fmt.format(std[key]) if key in std else ""

    rows = []
    for side, cam in (("left", calib.left), ("right", calib.right)):
        fovh, fovv = cam.fov_deg()
        rows += [
            (f"{side} fx (px)", f"{cam.fx:.3f}", s(f"{side}.fx")),
            (f"{side} fy (px)", f"{cam.fy:.3f}", s(f"{side}.fy")),
            (f"{side} cx (px)", f"{cam.cx:.3f}", s(f"{side}.cx")),
            (f"{side} cy (px)", f"{cam.cy:.3f}", s(f"{side}.cy")),
        ]
        names = ["k1", "k2", "k3", "k4"] if cam.fisheye else ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
        for n, v in zip(names, np.asarray(cam.D).ravel()):
            rows.append((f"{side} {n}", f"{v:.6f}", s(f"{side}.{n}", "{:.6f}")))
        rows.append((f"{side} field of view (°, horizontal x vertical)", f"{fovh:.2f} x {fovv:.2f}", ""))
    rx, ry, rz = calib.rotation_angles_deg()
    rows += [
        ("R about x (°)", f"{rx:.4f}", s("R.x_deg", "{:.4f}")),
        ("R about y (°)", f"{ry:.4f}", s("R.y_deg", "{:.4f}")),
        ("R about z (°)", f"{rz:.4f}", s("R.z_deg", "{:.4f}")),
    ]
    for a, v in zip("xyz", np.asarray(calib.T).ravel()):
        rows.append((f"T{a} (mm)", f"{v:.3f}", s(f"T.{a}_mm")))
    rows.append(("baseline (mm)", f"{calib.baseline_mm:.3f}", s("baseline_mm")))
    from stereorig.core.camera_settings import KEYS, WORDS, fmt

    cs = calib.camera_settings
    if not cs:
        rows.append(("camera settings", "not recorded (calibrated from image files)", ""))
    else:
        for side in ("left", "right"):
            for k in KEYS:
                v = (cs.get(side) or {}).get(k)
                rows.append(
                    (f"{side} {WORDS[k]}", "not reported by the driver" if v is None else fmt(k, v), "")
                )
    return rows


def depth_sigma_rows(calib, distances_m=(0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0)) -> list[tuple[float, ...]]:
    """(Z m, σZ mm at each SIGMA_D_PX): σZ = Z² σd / (f B)."""
    f, b = float(calib.left.fx), float(calib.baseline_mm)
    return [(z, *[(z * 1e3) ** 2 * sd / (f * b) for sd in SIGMA_D_PX]) for z in distances_m]


class _Page:
    """A reportlab canvas with a cursor that moves down the page."""

    def __init__(self, canvas, width, height, margin):
        self.c, self.w, self.h, self.m = canvas, width, height, margin
        self.y = height - margin

    def need(self, dy):
        if self.y - dy < self.m:
            self.c.showPage()
            self.y = self.h - self.m

    def text(self, line: str, size: float = 9, bold: bool = False, dy: float | None = None, x: float = 0):
        dy = dy or size * 1.35
        self.need(dy)
        self.c.setFont("Helvetica-Bold" if bold else "Helvetica", size)
        self.c.drawString(self.m + x, self.y - size, line)
        self.y -= dy

    def wrapped(self, line: str, size: float = 9, bold: bool = False, indent: float = 0):
        from reportlab.lib.utils import simpleSplit

        font = "Helvetica-Bold" if bold else "Helvetica"
        for part in simpleSplit(line, font, size, self.w - 2 * self.m - indent):
            self.text(part, size, bold, x=indent)

    def table(self, header, rows, widths, size: float = 8):
        self.text("", dy=2)
        for i, row in enumerate([header] + list(rows)):
            self.need(size * 1.4)
            self.c.setFont("Helvetica-Bold" if i == 0 else "Helvetica", size)
            x = self.m
            for cell, w in zip(row, widths):
                self.c.drawString(x, self.y - size, str(cell))
                x += w
            self.y -= size * 1.4

    def bars(self, labels, left, right, height=120, title=""):
        """Per-pair left/right bars with a px axis and the overall line."""
        c = self.c
        self.need(height + 30)
        x0, y0 = self.m + 30, self.y - height - 12
        w = self.w - 2 * self.m - 40
        top = max(1e-3, float(np.max(np.concatenate([left, right]))) * 1.15)
        c.setFont("Helvetica", 7)
        c.setStrokeColorRGB(0.6, 0.6, 0.6)
        for k in range(5):
            v = top * k / 4
            y = y0 + height * k / 4
            c.line(x0, y, x0 + w, y)
            c.drawRightString(x0 - 3, y - 2, f"{v:.3f}")
        n = len(labels)
        slot = w / max(1, n)
        for i, (lab, a, b) in enumerate(zip(labels, left, right)):
            xs = x0 + i * slot
            c.setFillColorRGB(0.26, 0.52, 0.96)
            c.rect(xs + 0.1 * slot, y0, 0.38 * slot, height * a / top, stroke=0, fill=1)
            c.setFillColorRGB(0.98, 0.55, 0.0)
            c.rect(xs + 0.5 * slot, y0, 0.38 * slot, height * b / top, stroke=0, fill=1)
            if n <= 40 or i % max(1, n // 25) == 0:
                c.setFillColorRGB(0, 0, 0)
                c.drawCentredString(xs + slot / 2, y0 - 9, str(lab))
        overall = float(np.sqrt(np.mean(np.concatenate([left, right]) ** 2)))
        y = y0 + height * overall / top
        c.setDash(3, 2)
        c.setStrokeColorRGB(0.1, 0.1, 0.1)
        c.line(x0, y, x0 + w, y)
        c.setDash()
        c.setFillColorRGB(0, 0, 0)
        c.drawString(
            x0, y0 + height + 4, f"{title}  (blue left, orange right; dashed: overall {overall:.3f} px)"
        )
        c.saveState()
        c.translate(self.m + 6, y0 + height / 2)
        c.rotate(90)
        c.drawCentredString(0, 0, "px")
        c.restoreState()
        self.y = y0 - 16

    def scatter(self, groups, size=150, title="", limit=None):
        """Residual vectors (dx, dy) of each group (left, right) in px, same scale."""
        c = self.c
        self.need(size + 30)
        pts = [np.asarray(g, float).reshape(-1, 2) for g in groups]
        allp = np.concatenate(pts) if pts else np.zeros((0, 2))
        lim = limit or max(0.2, float(np.percentile(np.abs(allp), 99.5)) * 1.1 if len(allp) else 1.0)
        c.setFont("Helvetica", 7)
        c.drawString(self.m, self.y - 8, title)
        for k, (name, p, col) in enumerate(
            zip(("left", "right"), pts, ((0.26, 0.52, 0.96), (0.98, 0.55, 0)))
        ):
            x0 = self.m + 20 + k * (size + 40)
            y0 = self.y - size - 14
            c.setStrokeColorRGB(0.6, 0.6, 0.6)
            c.rect(x0, y0, size, size, stroke=1, fill=0)
            c.line(x0 + size / 2, y0, x0 + size / 2, y0 + size)
            c.line(x0, y0 + size / 2, x0 + size, y0 + size / 2)
            c.setFillColorRGB(*col)
            q = np.clip(p / lim, -1, 1)
            for dx, dy in q:
                c.circle(x0 + size / 2 * (1 + dx), y0 + size / 2 * (1 - dy), 0.6, stroke=0, fill=1)
            c.setFillColorRGB(0, 0, 0)
            c.drawString(x0, y0 - 9, f"{name}: ±{lim:.2f} px, {len(p)} corners")
        self.y -= size + 30


def write_report_pdf(
    path,
    result,
    verdict,
    source: str = "",
    excluded: tuple = (),
    range_rows=(),
    coverage: dict | None = None,
    reading: str = "",
    sigma_map=None,
) -> Path:
    """Write the report (see the module docstring) atomically. *result* is a CalibrationResult,
    *verdict* its Verdict, *source* the rig's description, *excluded* the pair indices the
    technician left out, *range_rows* RangeRow-like rows (real_m, measured_m, rel_error,
    uncertainty_m, frames), *reading* how the pairs were read (which folder is which camera, a
    swap), *sigma_map* the depth σ over the view (depth_sigma_map.DepthSigmaMap)."""
    from reportlab.lib.pagesizes import A4
    from reportlab.lib.units import mm
    from reportlab.pdfgen import canvas

    c = result.calibration
    obs = result.observations
    buf = io.BytesIO()
    cv = canvas.Canvas(buf, pagesize=A4)
    cv.setTitle("stereorig calibration report")
    cv.setAuthor("stereorig")
    pg = _Page(cv, A4[0], A4[1], 15 * mm)
    pg.text("Stereo calibration report", 16, True, dy=22)
    pg.text(
        f"written {dt.datetime.now().strftime('%Y-%m-%d %H:%M')}   calibration created {c.created or '—'}", 8
    )
    pg.text("Rig", 11, True, dy=16)
    w, h = c.image_size
    pg.wrapped(f"source: {source or '—'}")
    if reading:
        pg.wrapped(f"pairs read: {reading}")
    pg.text(
        f"image size: {w} x {h} px   lens model: "
        + (
            "fisheye (Kannala–Brandt, k1..k4)"
            if c.fisheye
            else f"{np.asarray(c.left.D).size} distortion coefficients"
        )
    )
    b = obs.board
    pg.text(f"board: {b.to_spec()}  ({b.cols} x {b.rows}, square {b.square_mm} mm)")
    pg.text("Pairs", 11, True, dy=16)
    used = list(c.pairs_used)
    pg.wrapped(f"used ({len(used)}): {', '.join(str(i) for i in used)}")
    if excluded:
        pg.wrapped(
            f"excluded by the technician ({len(excluded)}): {', '.join(str(i) for i in sorted(excluded))}"
        )
    for r in obs.rejected:
        pg.wrapped(f"left out: pair {r.index} ({r.name}): {r.reason}", 8)
    pg.text("Verdict", 11, True, dy=16)
    pg.text(f"{verdict.grade.upper()}", 12, True, dy=16)
    deciding = set(verdict.deciding)
    for reason in verdict.reasons:
        pg.wrapped(("decides: " if reason in deciding else "") + reason, 9, bold=reason in deciding, indent=8)
    pg.text("Figures", 11, True, dy=16)
    pg.text(
        f"stereo RMS {c.rms:.3f} px   left {result.left_rms:.3f} px   right {result.right_rms:.3f} px   "
        f"epipolar RMS {result.epipolar_rms_px:.3f} px (max {result.epipolar_max_px:.3f} px)"
    )
    rx, ry, rz = c.rotation_angles_deg()
    pg.text(f"baseline {c.baseline_mm:.3f} mm   rotation {rx:+.3f}° / {ry:+.3f}° / {rz:+.3f}° (x / y / z)")
    pg.wrapped(bow_line(c))
    if coverage:
        pg.text("coverage: " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in coverage.items()))
    errs = np.asarray(c.per_view_errors, float).reshape(-1, 2)
    if len(errs):
        pg.bars(used[: len(errs)], errs[:, 0], errs[:, 1], title="reprojection error per pair (RMS, px)")
    res = result.residuals() if result.rvecs else []
    if res:
        pg.scatter(
            [np.concatenate([a for a, _ in res]), np.concatenate([b for _, b in res])],
            title="residuals: observed minus reprojected corner, every corner of every used pair",
        )
    cv.showPage()
    pg.y = pg.h - pg.m
    pg.text("Parameters (value, standard deviation)", 11, True, dy=16)
    pg.table(("parameter", "value", "std. dev."), parameter_rows(c), (60 * mm, 45 * mm, 40 * mm))
    pg.text("Rectification check", 11, True, dy=16)
    per = np.asarray(result.per_pair_epipolar_px, float).ravel()
    if len(per):
        pg.wrapped(
            "vertical mismatch of the corners after rectification, RMS per pair (px): "
            + ", ".join(f"{i}: {v:.3f}" for i, v in zip(used, per))
        )
    pg.text("Depth uncertainty", 11, True, dy=16)
    pg.wrapped(
        "sigma Z = Z² sigma_d / (f B): the error a disparity error sigma_d makes at distance Z with "
        f"this focal length and baseline (f {c.left.fx:.1f} px, B {c.baseline_mm:.2f} mm)."
    )
    pg.table(
        ("Z (m)", *[f"sigma Z at sigma_d {sd} px (mm)" for sd in SIGMA_D_PX]),
        [(f"{z:.1f}", *[f"{v:.1f}" for v in vals]) for z, *vals in depth_sigma_rows(c)],
        (30 * mm, 50 * mm, 50 * mm),
    )
    if sigma_map is not None:
        _sigma_map_figure(pg, sigma_map)
    if range_rows:
        pg.text("Range check", 11, True, dy=16)
        pg.table(
            ("real m", "measured m", "error %", "± mm", "frames"),
            [
                (
                    f"{r.real_m:.3f}",
                    f"{r.measured_m:.4f}",
                    f"{100 * r.rel_error:+.3f}",
                    f"{1000 * r.uncertainty_m:.1f}",
                    r.frames,
                )
                for r in range_rows
            ],
            (25 * mm, 30 * mm, 25 * mm, 25 * mm, 20 * mm),
        )
    cv.showPage()
    cv.save()
    return atomic_write_bytes(path, buf.getvalue())


def write_outcome_report(path, outcome, range_rows=()) -> Path:
    """The report of a calibration run (workflow.CalibrationOutcome): what the Calibrate step's
    *Save report…* and ``stereorig calibrate --report`` both write."""
    return write_report_pdf(
        path,
        outcome.result,
        outcome.verdict,
        source=outcome.source,
        excluded=tuple(outcome.reading.excluded),
        range_rows=range_rows,
        coverage=outcome.coverage,
        reading=outcome.reading.describe(),
        sigma_map=_outcome_sigma_map(outcome),
    )


def _outcome_sigma_map(outcome):
    from stereorig.core.calibrate.depth_sigma_map import outcome_sigma_map
    from stereorig.core.errors import StereorigError

    try:
        return outcome_sigma_map(outcome)
    except (StereorigError, np.linalg.LinAlgError):  # a report without the map, never none at all
        return None


def _sigma_map_figure(pg: _Page, smap, width: float = 400):
    """The depth σ map (issue 26): a cell per grid point of the left image, viridis-coloured."""
    import cv2

    from stereorig.core.calibrate.depth_sigma_map import short_value

    pg.text("Where depth is least certain", 11, True, dy=16)
    line = (
        f"{smap.describe()} (the working distance; from the calibration's covariance, over the left "
        "image; grey: not seen by both cameras)." + (f" Advice: {smap.advice()}." if smap.advice() else "")
    )
    pg.wrapped(line.replace("σ", "sigma"))  # the PDF's standard fonts have no Greek
    s = smap.sigma_pct
    ny, nx = s.shape
    w, h = smap.image_size
    height = width * h / w
    pg.need(height + 20)
    c = pg.c
    top = min(smap.max_pct, 10 * smap.median_pct) if np.isfinite(smap.max_pct) else 1.0
    u8 = np.clip(255 * np.nan_to_num(s) / max(top, 1e-12), 0, 255).astype(np.uint8)
    bgr = cv2.applyColorMap(u8, cv2.COLORMAP_VIRIDIS)
    cw, ch = width / nx, height / ny
    x0, y0 = pg.m, pg.y - 4
    c.setFont("Helvetica", 6)
    for r in range(ny):
        for k in range(nx):
            ok = np.isfinite(s[r, k])
            b, g, rr = (bgr[r, k] / 255.0) if ok else (0.6, 0.6, 0.6)
            c.setFillColorRGB(rr, g, b)
            c.rect(x0 + k * cw, y0 - (r + 1) * ch, cw, ch, stroke=0, fill=1)
            if ok:
                c.setFillColorRGB(*((0, 0, 0) if u8[r, k] > 150 else (1, 1, 1)))
                c.drawCentredString(x0 + (k + 0.5) * cw, y0 - (r + 0.62) * ch, short_value(s[r, k]))
    c.setFillColorRGB(0, 0, 0)
    c.drawString(x0 + width + 6, y0 - 8, f"yellow: {top:.2g} % and over")
    c.drawString(x0 + width + 6, y0 - 18, "sigma of depth, %")
    pg.y = y0 - height - 10
