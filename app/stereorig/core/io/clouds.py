"""Point clouds: PLY (binary or ASCII, via plyfile) and PCD."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from stereorig.core.atomic import atomic_write_bytes, atomic_write_text
from stereorig.core.errors import FormatError


# -- point clouds ----------------------------------------------------------------------------
def write_ply(path: str | Path, xyz: np.ndarray, rgb: np.ndarray | None = None, binary: bool = True) -> Path:
    """PLY with float32 x y z (metres) and uchar red green blue; binary little-endian or ASCII."""
    from plyfile import PlyData, PlyElement

    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    dt = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    if rgb is not None:
        dt += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    v = np.empty(len(xyz), dtype=dt)
    v["x"], v["y"], v["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if rgb is not None:
        rgb = np.asarray(rgb, np.uint8).reshape(-1, 3)
        v["red"], v["green"], v["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    el = PlyElement.describe(v, "vertex")
    buf = io.BytesIO()
    PlyData([el], text=not binary, byte_order="<", comments=["stereorig point cloud, metres"]).write(buf)
    return atomic_write_bytes(path, buf.getvalue())


def read_ply(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    from plyfile import PlyData

    try:
        with open(path, "rb") as f:
            ply = PlyData.read(f)
        v = ply["vertex"].data
        xyz = np.stack([v["x"], v["y"], v["z"]], -1).astype(np.float32)
        rgb = None
        if all(c in v.dtype.names for c in ("red", "green", "blue")):
            rgb = np.stack([v["red"], v["green"], v["blue"]], -1).astype(np.uint8)
    except FileNotFoundError:
        raise FormatError(f"no PLY file at {path}") from None
    except (KeyError, ValueError, TypeError, EOFError, OSError, IndexError) as e:
        raise FormatError(f"{path} is not a readable PLY point cloud ({e})") from None
    except Exception as e:  # plyfile raises its own PlyParseError/PlyHeaderParseError
        if type(e).__module__.startswith("plyfile"):
            raise FormatError(f"{path} is not a readable PLY point cloud ({e})") from None
        raise
    return xyz, rgb


def write_pcd(path: str | Path, xyz: np.ndarray, rgb: np.ndarray | None = None, binary: bool = True) -> Path:
    """PCL's PCD v0.7 with x y z (metres) and packed rgb."""
    xyz = np.asarray(xyz, np.float32).reshape(-1, 3)
    n = len(xyz)
    fields = "x y z" + (" rgb" if rgb is not None else "")
    count = 4 if rgb is not None else 3
    header = (
        "# .PCD v0.7 - Point Cloud Data file format (stereorig, metres)\nVERSION 0.7\n"
        f"FIELDS {fields}\nSIZE {' '.join(['4'] * count)}\n"
        f"TYPE {' '.join(['F'] * 3 + (['U'] if rgb is not None else []))}\n"
        f"COUNT {' '.join(['1'] * count)}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
        f"DATA {'binary' if binary else 'ascii'}\n"
    )
    if rgb is not None:
        c = np.asarray(rgb, np.uint32).reshape(-1, 3)
        packed = (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]
    if binary:
        if rgb is None:
            body = xyz.astype("<f4").tobytes()
        else:
            rec = np.empty(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4")])
            rec["x"], rec["y"], rec["z"], rec["rgb"] = xyz[:, 0], xyz[:, 1], xyz[:, 2], packed
            body = rec.tobytes()
        return atomic_write_bytes(path, header.encode("ascii") + body)
    lines = io.StringIO()
    for i in range(n):
        lines.write(f"{xyz[i, 0]:.6f} {xyz[i, 1]:.6f} {xyz[i, 2]:.6f}")
        lines.write(f" {int(packed[i])}\n" if rgb is not None else "\n")
    return atomic_write_text(path, header + lines.getvalue())


def read_pcd(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read the PCD files write_pcd produces (x y z [rgb], ascii or binary)."""
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise FormatError(f"cannot read {path}: {e.strerror or e}") from None
    end = data.find(b"\nDATA ")
    if end < 0:
        raise FormatError(f"{path} is not a PCD file (no DATA line)")
    nl = data.find(b"\n", end + 1)
    header = data[:nl].decode("ascii", "replace")
    kv = {
        ln.split(" ", 1)[0]: ln.split(" ", 1)[1]
        for ln in header.splitlines()
        if " " in ln and not ln.startswith("#")
    }
    fields = kv.get("FIELDS", "").split()
    try:
        n = int(kv["POINTS"])
    except (KeyError, ValueError):
        raise FormatError(f"{path}: PCD header without a valid POINTS") from None
    if n < 0 or n > 500_000_000 or fields[:3] != ["x", "y", "z"]:
        raise FormatError(f"{path}: unsupported PCD header (fields {fields}, {n} points)")
    has_rgb = "rgb" in fields
    body = data[nl + 1 :]
    if kv["DATA"].strip() == "binary":
        dt = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")] + ([("rgb", "<u4")] if has_rgb else [])
        if len(body) < n * np.dtype(dt).itemsize or n < 0:
            raise FormatError(f"{path}: PCD data is short")
        rec = np.frombuffer(body[: n * np.dtype(dt).itemsize], dtype=dt)
        xyz = np.stack([rec["x"], rec["y"], rec["z"]], -1)
        packed = rec["rgb"] if has_rgb else None
    else:
        try:
            arr = np.loadtxt(io.StringIO(body.decode("ascii")), ndmin=2)
        except (ValueError, UnicodeDecodeError) as e:
            raise FormatError(f"{path}: PCD data is damaged ({e})") from None
        if arr.shape[0] != n or arr.shape[1] < 3 + has_rgb:
            raise FormatError(f"{path}: PCD says {n} points but holds {arr.shape[0]}")
        xyz = arr[:, :3].astype(np.float32)
        packed = arr[:, 3].astype(np.uint32) if has_rgb else None
    rgb = None
    if packed is not None:
        rgb = np.stack([(packed >> 16) & 255, (packed >> 8) & 255, packed & 255], -1).astype(np.uint8)
    return xyz.astype(np.float32), rgb
