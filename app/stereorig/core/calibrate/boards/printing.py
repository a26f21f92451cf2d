"""Printable boards: :func:`render_board` writes a board at exact physical scale as PNG, PDF
or SVG on a chosen paper, with its spec and a 100 mm bar to check the print's scale; a board too
large for the paper can be scaled down to fit (:func:`fit_to_paper`), its sheet naming the size
printed."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_bytes, atomic_write_text
from stereorig.core.calibrate.boards.spec import BoardSpec
from stereorig.core.errors import BoardError

PAPER_MM = {"a4": (210.0, 297.0), "letter": (215.9, 279.4), "a3": (297.0, 420.0)}


MARGIN_MM = 8.0  # inside most printers' unprintable border
TEXT_MM = 14.0  # the caption and the 100 mm bar under the pattern


def _paper(paper: str) -> tuple[float, float]:
    if paper not in PAPER_MM:
        raise BoardError(f"unknown paper '{paper}' (use {', '.join(PAPER_MM)})")
    return PAPER_MM[paper]


def _layout(spec: BoardSpec, paper: str) -> tuple[float, float, float, float, bool]:
    """Paper size (mm) and the board's offset on it; landscape if the board fits only so."""
    pw, ph = _paper(paper)
    bw, bh = spec.size_mm
    for landscape in (False, True):
        w, h = (ph, pw) if landscape else (pw, ph)
        if bw + 2 * MARGIN_MM <= w and bh + 2 * MARGIN_MM + TEXT_MM <= h:
            return w, h, (w - bw) / 2, MARGIN_MM, landscape
    raise BoardError(
        f"the board ({bw:g} x {bh:g} mm) does not fit on {paper} paper; use smaller squares or a larger paper"
    )


def fit_to_paper(spec: BoardSpec, paper: str = "a4") -> tuple[BoardSpec, str]:
    """The board as it can be printed on *paper*: itself if it fits, else the same board with
    its squares (and markers, in proportion) scaled down to the largest size that fits, in
    steps of 0.5 mm (markers 0.1 mm), and a sentence saying so ("" when not scaled)."""
    pw, ph = _paper(paper)
    try:
        _layout(spec, paper)
        return spec, ""
    except BoardError:
        pass
    sx, sy = spec.squares
    room = max(
        min((w - 2 * MARGIN_MM) / sx, (h - 2 * MARGIN_MM - TEXT_MM) / sy) for w, h in ((pw, ph), (ph, pw))
    )
    square = float(np.floor(room * 2) / 2)
    marker = float(np.floor(spec.marker_mm * square / spec.square_mm * 10) / 10) if spec.marker_mm else 0.0
    if square < 1.0 or (spec.kind == "charuco" and marker <= 0):
        raise BoardError(f"the board does not fit on {paper} paper even with 1 mm squares")
    fitted = BoardSpec(spec.kind, spec.cols, spec.rows, square, marker, spec.dictionary)
    said = f"{spec.square_mm:g} mm squares do not fit on {paper} paper: printed with {square:g} mm squares"
    if spec.kind == "charuco":
        said += f" and {marker:g} mm markers"
    return fitted, said + f"; calibrate with {fitted.to_spec()} (written on the sheet)"


def _caption(spec: BoardSpec, note: str = "") -> list[str]:
    first = f"stereorig board  {spec.to_spec()}"
    if note:
        first += "  (squares scaled down to fit the paper)"
    return [
        first,
        f"{spec.describe()}; pattern {spec.size_mm[0]:g} x {spec.size_mm[1]:g} mm.",
        "Print at 100 % (no 'fit to page'); check that the bar below measures 100 mm.",
    ]


def render_board(
    spec: BoardSpec, path: str | Path, dpi: int = 300, paper: str = "a4", fit: bool = False
) -> Path:
    """Write a printable board at exact physical scale as PNG (at *dpi*), PDF or SVG. *fit*: a
    board too large for the paper is printed with smaller squares (fit_to_paper), the sheet
    saying the size printed; otherwise it is refused."""
    path = Path(path)
    ext = path.suffix.lower()
    note = ""
    if fit:
        spec, note = fit_to_paper(spec, paper)
    w, h, ox, oy, _ = _layout(spec, paper)
    if ext == ".png":
        return _render_png(spec, path, dpi, w, h, ox, oy, note)
    if ext == ".pdf":
        return _render_pdf(spec, path, w, h, ox, oy, note)
    if ext == ".svg":
        return _render_svg(spec, path, w, h, ox, oy, note)
    raise BoardError(f"cannot write a board as '{ext}': use .png, .pdf or .svg")


def _cells(spec: BoardSpec) -> list[tuple[float, float, float, float]]:
    """Black rectangles of the pattern as (x, y, w, h) in mm from the pattern's top-left."""
    sq = spec.square_mm
    sx, sy = spec.squares
    rects = []
    for j in range(sy):
        for i in range(sx):
            if (i + j) % 2 == 0:
                rects.append((i * sq, j * sq, sq, sq))
    if spec.kind == "charuco":
        # OpenCV's ChArUco: markers sit in the white squares; draw their modules exactly.
        rects = []
        board = spec.charuco_board()
        dic = board.getDictionary()
        n = dic.markerSize + 2  # with a one-module black border
        ids = board.getIds().ravel()
        mod = spec.marker_mm / n
        k = 0
        for j in range(sy):
            for i in range(sx):
                black_square = (i + j) % 2 == 0
                if black_square:
                    rects.append((i * sq, j * sq, sq, sq))
                else:
                    bits = cv2.aruco.generateImageMarker(dic, int(ids[k]), n, borderBits=1)
                    k += 1
                    x0 = i * sq + (sq - spec.marker_mm) / 2
                    y0 = j * sq + (sq - spec.marker_mm) / 2
                    for r in range(n):
                        for c in range(n):
                            if bits[r, c] < 128:
                                rects.append((x0 + c * mod, y0 + r * mod, mod, mod))
    return rects


def _render_png(spec, path, dpi, w, h, ox, oy, note="") -> Path:
    import io

    from PIL import Image, ImageDraw, ImageFont

    if not (50 <= dpi <= 2400):
        raise BoardError("the DPI must be between 50 and 2400")
    px = dpi / 25.4
    img = Image.new("L", (int(round(w * px)), int(round(h * px))), 255)
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=max(8, int(3 * px)))
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    for x, y, rw, rh in _cells(spec):
        x0, y0 = (ox + x) * px, (oy + y) * px
        draw.rectangle([round(x0), round(y0), round(x0 + rw * px) - 1, round(y0 + rh * px) - 1], fill=0)
    ty = (oy + spec.size_mm[1] + 4) * px
    for i, line in enumerate(_caption(spec, note)):
        draw.text((ox * px, ty + i * 4.5 * px), line, fill=0, font=font)
    by = ty + 14 * px
    draw.rectangle([round(ox * px), round(by), round((ox + 100) * px) - 1, round(by + 1.5 * px)], 0)
    buf = io.BytesIO()
    img.save(buf, format="PNG", dpi=(dpi, dpi))
    return atomic_write_bytes(path, buf.getvalue())


def _render_pdf(spec, path, w, h, ox, oy, note="") -> Path:
    import io

    from reportlab.lib.units import mm
    from reportlab.pdfgen import canvas

    buf = io.BytesIO()
    c = canvas.Canvas(buf, pagesize=(w * mm, h * mm))
    c.setTitle(f"stereorig board {spec.to_spec()}")
    c.setFillColorRGB(0, 0, 0)
    for x, y, rw, rh in _cells(spec):  # PDF y axis points up
        c.rect((ox + x) * mm, (h - oy - y - rh) * mm, rw * mm, rh * mm, stroke=0, fill=1)
    ty = h - (oy + spec.size_mm[1] + 5)
    c.setFont("Helvetica", 8)
    for i, line in enumerate(_caption(spec, note)):
        c.drawString(ox * mm, (ty - i * 4) * mm, line)
    c.rect(ox * mm, (ty - 14) * mm, 100 * mm, 1.5 * mm, stroke=0, fill=1)
    c.showPage()
    c.save()
    return atomic_write_bytes(path, buf.getvalue())


def _render_svg(spec, path, w, h, ox, oy, note="") -> Path:
    from xml.sax.saxutils import escape

    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:g}mm" height="{h:g}mm" '
        f'viewBox="0 0 {w:g} {h:g}">',
        f"<title>stereorig board {escape(spec.to_spec())}</title>",
        f'<rect x="0" y="0" width="{w:g}" height="{h:g}" fill="white"/>',
        '<g fill="black" shape-rendering="crispEdges">',
    ]
    for x, y, rw, rh in _cells(spec):
        out.append(f'<rect x="{ox + x:.4f}" y="{oy + y:.4f}" width="{rw:.4f}" height="{rh:.4f}"/>')
    out.append("</g>")
    ty = oy + spec.size_mm[1] + 6
    for i, line in enumerate(_caption(spec, note)):
        out.append(
            f'<text x="{ox:g}" y="{ty + i * 4:g}" font-family="sans-serif" font-size="3">'
            f"{escape(line)}</text>"
        )
    out.append(f'<rect x="{ox:g}" y="{ty + 10:g}" width="100" height="1.5" fill="black"/>')
    out.append("</svg>")
    return atomic_write_text(path, "\n".join(out) + "\n")
