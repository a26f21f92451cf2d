"""Image files: reading images and pairing two folders of them, PFM (Middlebury: rows
bottom-to-top, +inf = invalid) and 16-bit depth PNG (mm)."""

from __future__ import annotations

import glob
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from stereorig.core.atomic import atomic_write_bytes, atomic_write_image
from stereorig.core.errors import FormatError, SourceError

IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def natural_key(path: str | Path):
    s = Path(path).name
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", s)]


def list_images(spec: str | Path) -> list[Path]:
    """Images in a folder, or matching a glob, in natural sorted order."""
    spec = str(spec)
    if os.path.isdir(spec):
        files = [p for p in Path(spec).iterdir() if p.suffix.lower() in IMAGE_EXTS]
    else:
        files = [Path(p) for p in glob.glob(spec) if Path(p).suffix.lower() in IMAGE_EXTS]
    return sorted(files, key=natural_key)


MAX_IMAGE_PIXELS = 64_000_000  # 8K side-by-side (15360x4320) fits; larger is no camera's image


def image_size(path: str | Path) -> tuple[int, int] | None:
    """(width, height) from the file's header, without decoding it (Pillow); None if Pillow
    cannot tell (OpenCV may still read the file)."""
    import warnings

    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pillow's decompression-bomb warning: we judge below
            with Image.open(path) as im:
                return im.size
    except Image.DecompressionBombError as e:  # past Pillow's own limit: certainly past ours
        m = re.search(r"\((\d+) pixels\)", str(e))
        n = int(m[1]) if m else 10**12
        return (n, 1)  # the pixel count is what is judged
    except Exception:
        return None


def read_image(path: str | Path, flags=cv2.IMREAD_COLOR) -> np.ndarray:
    """Read an image; SourceError with the file name if it is missing, not an image, or larger
    than MAX_IMAGE_PIXELS (checked from its header before anything is decoded)."""
    path = Path(path)
    size = image_size(path) if path.is_file() else None
    if size is not None and size[0] * size[1] > MAX_IMAGE_PIXELS:
        dims = f"{size[0]}x{size[1]} pixels" if size[1] > 1 else f"{size[0] / 1e6:.0f} megapixels"
        raise SourceError(
            f"{path} is {dims}: larger than any camera's image (the limit is "
            f"{MAX_IMAGE_PIXELS / 1e6:.0f} megapixels)"
        )
    try:
        data = np.fromfile(str(path), np.uint8)
    except OSError as e:
        raise SourceError(f"cannot read {path}: {e.strerror or e}") from None
    img = cv2.imdecode(data, flags) if data.size else None
    if img is None:
        raise SourceError(f"{path} is not a readable image (empty, damaged or not an image)")
    return img


SAME_IMAGES = "left and right are the same images — choose the other camera's"


def refuse_same_images(left_files, right_files):
    """SourceError when the two sides name the same files (one folder, glob or file for both)."""

    def real(p):
        try:
            return Path(p).resolve()
        except OSError:
            return Path(p).absolute()

    same = {real(p) for p in left_files} & {real(p) for p in right_files}
    if same:
        raise SourceError(f"{SAME_IMAGES} ({len(same)} file(s) on both sides, e.g. {sorted(same)[0].name})")


def image_pairs(left: str | Path, right: str | Path) -> list[tuple[Path, Path]]:
    """Pair the images of two folders (or globs) in sorted order; their counts must match."""
    lf, rf = list_images(left), list_images(right)
    if not lf:
        raise SourceError(f"no images found in {left}")
    if not rf:
        raise SourceError(f"no images found in {right}")
    refuse_same_images(lf, rf)
    if len(lf) != len(rf):
        raise SourceError(
            f"{len(lf)} left images but {len(rf)} right images: the folders must hold the same "
            "number of images, paired in sorted order"
        )
    return list(zip(lf, rf))


# -- PFM -----------------------------------------------------------------------------------
def write_pfm(path: str | Path, image: np.ndarray) -> Path:
    """Write a float32 image as PFM (little-endian, rows bottom-to-top); NaN is written as +inf
    (Middlebury's 'unknown')."""
    a = np.asarray(image, np.float32)
    if a.ndim == 3 and a.shape[2] == 3:
        header = "PF"
    elif a.ndim == 2:
        header = "Pf"
    else:
        raise FormatError("PFM holds one or three channels")
    a = np.where(np.isnan(a), np.float32(np.inf), a)
    h, w = a.shape[:2]
    body = np.flipud(a).astype("<f4").tobytes()
    return atomic_write_bytes(path, f"{header}\n{w} {h}\n-1\n".encode("ascii") + body)


def read_pfm(path: str | Path) -> np.ndarray:
    """Read PFM into top-to-bottom float32 rows (inf kept as inf)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read {path}: {e.strerror or e}") from None
    return parse_pfm(data, str(path))


_PFM_HEADER = re.compile(rb"\A(P[Ff])\s+(\d+)\s+(\d+)\s+([-+]?[0-9.eE+-]+)\s")


def parse_pfm(data: bytes, name: str = "PFM data") -> np.ndarray:
    m = _PFM_HEADER.match(data[:256])
    if not m:
        raise FormatError(f"{name} is not a PFM file (bad header)")
    channels = 3 if m[1] == b"PF" else 1
    w, h = int(m[2]), int(m[3])
    try:
        scale = float(m[4])
    except ValueError:
        raise FormatError(f"{name}: bad PFM scale") from None
    if w <= 0 or h <= 0 or w > 100000 or h > 100000 or scale == 0 or not math.isfinite(scale):
        raise FormatError(f"{name}: implausible PFM header ({w}x{h}, scale {scale})")
    need = w * h * channels * 4
    body = data[m.end() : m.end() + need]
    if len(body) < need:
        raise FormatError(f"{name}: PFM data is short ({len(body)} of {need} bytes)")
    a = np.frombuffer(body, dtype="<f4" if scale < 0 else ">f4").astype(np.float32)
    a = a.reshape((h, w, 3) if channels == 3 else (h, w))
    return np.ascontiguousarray(np.flipud(a))


# -- images ---------------------------------------------------------------------------------
def write_depth_png(path: str | Path, depth_mm: np.ndarray) -> Path:
    """16-bit PNG, millimetres, 0 = invalid (depths beyond 65.535 m are invalid too)."""
    d = np.asarray(depth_mm, np.float64)
    ok = np.isfinite(d) & (d > 0) & (d < 65535.5)
    out = np.zeros(d.shape, np.uint16)
    out[ok] = np.rint(d[ok]).astype(np.uint16)
    return atomic_write_image(path, out)


def read_depth_png(path: str | Path) -> np.ndarray:
    img = read_image(path, cv2.IMREAD_UNCHANGED)
    if img.dtype != np.uint16 or img.ndim != 2:
        raise FormatError(f"{path} is not a 16-bit depth PNG")
    d = img.astype(np.float32)
    d[img == 0] = np.nan
    return d


_LUTS: dict[str, np.ndarray] = {}


# -- one folder holding both cameras -----------------------------------------------------------
# Name rules, tried in order: the first that pairs at least one image wins. Each maps a file's
# stem to (side, key); files with the same key on the two sides are a pair.
_SIDE_WORDS = {"left": 0, "l": 0, "right": 1, "r": 1, "0": 0, "1": 1}
_RULES = (
    ("left*/right* (OpenCV's samples)", re.compile(r"^(left|right)[_\-. ]?(?P<key>.*)$", re.I)),
    ("*_left/*_right", re.compile(r"^(?P<key>.*?)[_\-. ]?(left|right)$", re.I)),
    ("*_L/*_R", re.compile(r"^(?P<key>.*?)[_\-. ](l|r)$", re.I)),
    ("L*/R*", re.compile(r"^(l|r)[_\-. ](?P<key>.*)$", re.I)),
    ("im0/im1 (Middlebury)", re.compile(r"^(?P<key>.*?)im([01])$", re.I)),
    ("cam0*/cam1*", re.compile(r"^cam([01])[_\-. ]?(?P<key>.*)$", re.I)),
)
_SUBFOLDERS = (("left", "right"), ("cam0", "cam1"), ("l", "r"), ("image_0", "image_1"), ("im0", "im1"))


@dataclass(frozen=True)
class FolderPairing:
    """How the images of one folder were paired: the rule found, the pairs (left, right) in
    natural order, and the image files that have no partner."""

    rule: str
    pairs: list
    unpaired: list

    def describe(self) -> str:
        first = f"; first pair {self.pairs[0][0].name} + {self.pairs[0][1].name}" if self.pairs else ""
        rest = f"; {len(self.unpaired)} file(s) left unpaired" if self.unpaired else ""
        n = len(self.pairs)
        return f"{n} pair{'s' if n != 1 else ''} by the rule {self.rule}{first}{rest}"


def _side_of(match) -> int:
    words = [g for g in match.groups() if g is not None and g != match.group("key")]
    return _SIDE_WORDS[words[0].lower()]


def pair_folder(folder: str | Path) -> FolderPairing:
    """Pair the images of one folder holding both cameras' images (left01/right01, *_L/*_R,
    im0/im1, ...) or two subfolders (left/ + right/, cam0/ + cam1/). SourceError when no rule
    pairs anything, with what the folder holds."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SourceError(f"{folder} is not a folder")
    subs = {p.name.lower(): p for p in folder.iterdir() if p.is_dir()}
    for a, b in _SUBFOLDERS:
        if a in subs and b in subs:
            lf, rf = list_images(subs[a]), list_images(subs[b])
            n = min(len(lf), len(rf))
            if n:
                return FolderPairing(f"{subs[a].name}/ + {subs[b].name}/ in sorted order",
                                     list(zip(lf[:n], rf[:n])), lf[n:] + rf[n:])  # fmt: skip
    files = list_images(folder)
    if not files:
        raise SourceError(f"no images found in {folder}")
    for rule, rx in _RULES:
        sides: tuple[dict, dict] = ({}, {})
        for f in files:
            m = rx.match(f.stem)
            if m:
                sides[_side_of(m)].setdefault(m.group("key").lower(), f)
        keys = sorted(set(sides[0]) & set(sides[1]), key=lambda k: natural_key(k))
        if keys:
            pairs = [(sides[0][k], sides[1][k]) for k in keys]
            used = {p for pr in pairs for p in pr}
            return FolderPairing(rule, pairs, [f for f in files if f not in used])
    names = ", ".join(f.name for f in files[:4])
    raise SourceError(
        f"cannot tell the left and right images apart in {folder} ({len(files)} images: {names}…): "
        "name them left*/right*, *_L/*_R or im0/im1, or put them in left/ and right/"
    )


def resolve_pairs(left: str | Path, right: str | Path | None = None) -> list[tuple[Path, Path]]:
    """Pairs from two folders or globs, or from one folder holding both cameras (*right* None
    or empty)."""
    if isinstance(left, str) and not left.strip():  # an empty field read "no images found in ."
        raise SourceError("choose the image folders: the left and right ones, or one holding both cameras")
    if right in (None, ""):
        return pair_folder(left).pairs
    return image_pairs(left, right)
