"""A board that is not flat: its bow, solved jointly with the stereo rig (mrcal's model).

A printed board bows. Along its normal the corners stand out by
z = kx (1 − x²) + ky (1 − y²), x, y scaled to [−1, 1] over the inner corners, so kx and ky
are how far the middle stands out of the plane of the edges (mm, board units); positive: the
middle stands towards the cameras (the printed face is convex). OpenCV cannot model it: a bow
of 0.8 / −0.4 mm on a 240 x 150 mm board puts the focal lengths 0.8-1.0 % off while the RMS,
the verdict and the cross-validation look fine (docs/accuracy.md, *A board that is not flat*).

:func:`refine` is a bundle adjustment after OpenCV's stereo solve: both cameras' intrinsics
and distortion (those the options fix stay fixed), R, T, every pair's board pose and (kx, ky),
by Levenberg–Marquardt on the analytic Jacobian ``covariance`` builds for the same problem (plus
the bow's two columns), the poses eliminated at each step (Schur complement: a system of the
~26 global parameters, not of all ~150), starting from OpenCV's solution. The covariance then
carries the bow as a parameter eliminated with the board poses (``covariance.rig_information``),
which gives kx, ky their σ (:func:`warp_std`)."""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.core.calibrate.covariance import N_INTR, _free_mask, _pose_rows, rig_theta, with_theta
from stereorig.core.errors import CalibrationError

NORMAL = np.array([0.0, 0.0, -1.0])  # board frame: +z points away from the cameras
LARGE_MM = 0.3  # a bow above this is worth gluing the print flat (mrcal: 0.13 mm on honeycomb)
ADVICE = "glue the print to glass or aluminium"


def warp_basis(board) -> np.ndarray:
    """(1 − x², 1 − y²) of every inner corner of *board* (N, 2), x, y in [−1, 1] over them."""
    p = np.asarray(board.object_points(), np.float64)[:, :2]
    lo, hi = p.min(axis=0), p.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    u = 2.0 * (p - lo) / span - 1.0
    return 1.0 - u**2


def warped_points(board, warp) -> np.ndarray:
    """The board's corners (N, 3, float64) on the bowed surface *warp* (kx, ky), or flat."""
    obj = np.asarray(board.object_points(), np.float64)
    if warp is None:
        return obj
    z = warp_basis(board) @ np.asarray(warp, float).reshape(2)
    return obj + z[:, None] * NORMAL


def pose_blocks(c, pts, basis, rv, tv, ni: int):
    """One pair's Jacobian of its corners in both views (4m rows: left u, v…, right u, v…) as
    (rig columns, bow columns (4m, 2), pose columns (4m, 6)), and the projections (left, right)
    of *pts* (its corners on the bowed board)."""
    n_rig = 2 * ni + 6
    rows, pl, pr = _pose_rows(c, pts, rv, tv, 0, ni, n_rig, n_rig + 6)
    # a corner moved by dX in the board frame moves in the left camera frame by Rl dX, as a
    # change of the pose's translation would: d(pixel)/dX = d(pixel)/dt · Rl (both views)
    Rl, _ = cv2.Rodrigues(np.asarray(rv, float).reshape(3, 1))
    d_dn = rows[:, n_rig + 3 : n_rig + 6] @ (Rl @ NORMAL)
    b = np.vstack([np.repeat(basis, 2, axis=0)] * 2)  # rows u0, v0, u1, … per view
    return rows[:, :n_rig], d_dn[:, None] * b, rows[:, n_rig:], pl, pr


def free_columns(n_dist: int, options: dict, aspect: tuple) -> np.ndarray:
    """Which rig parameters the bundle adjustment moves (the options' fixed ones stay)."""
    free = _free_mask(n_dist, options)
    ni = N_INTR + n_dist
    if not options.get("joint", True):
        free[: 2 * ni] = False  # the per-camera intrinsics are kept
    if aspect:
        free[1] = free[ni + 1] = False  # fy follows fx
    return free


def refine(calib, board, pairs, rvecs, tvecs, max_iter: int = 50, tol: float = 1e-10):
    """Bundle-adjust *calib* (a StereoCalibration from OpenCV's solve, with its ``options``)
    and the board poses (rvecs, tvecs: the board in the left camera) over the used *pairs*
    (PairObservation), with the board's bow. Returns (calibration, rvecs, tvecs, (kx, ky),
    per-view RMS (n, 2), RMS)."""
    opts = calib.options or {}
    n_dist = np.asarray(calib.left.D).size
    ni = N_INTR + n_dist
    aspect = ()
    if opts.get("fix_aspect_ratio"):
        aspect = (calib.left.fy / calib.left.fx, calib.right.fy / calib.right.fx)
    free = free_columns(n_dist, opts, aspect)
    fidx = np.flatnonzero(free)
    theta0 = rig_theta(calib)
    basis_all = warp_basis(board)
    obj_all = np.asarray(board.object_points(), np.float64)
    n = len(pairs)
    obs = [np.concatenate([p.left.ravel(), p.right.ravel()]).astype(np.float64) for p in pairs]
    # x: the free rig parameters, (kx, ky), then the poses (rvec, tvec) pair by pair
    x0 = np.concatenate(
        [
            theta0[fidx],
            np.zeros(2),
            np.concatenate([np.r_[np.ravel(rv), np.ravel(tv)] for rv, tv in zip(rvecs, tvecs)]),
        ]
    )

    def unpack(x):
        th = theta0.copy()
        th[fidx] = x[: len(fidx)]
        for base, a in zip((0, ni), aspect):
            th[base + 1] = a * th[base]
        return th, x[len(fidx) + 2 :].reshape(n, 6), x[len(fidx) : len(fidx) + 2]

    def evaluate(x):
        """Per pair: residuals (projected − observed), global and pose Jacobian blocks."""
        th, poses, warp = unpack(x)
        c = with_theta(calib, th)
        out = []
        for k, p in enumerate(pairs):
            basis = basis_all[p.ids]
            pts = obj_all[p.ids] + (basis @ warp)[:, None] * NORMAL
            jr, jw, jp, pl, pr = pose_blocks(c, pts, basis, poses[k, :3], poses[k, 3:], ni)
            for base, a in zip((0, ni), aspect):
                jr[:, base] += a * jr[:, base + 1]
            r = np.concatenate([pl.ravel(), pr.ravel()]) - obs[k]
            out.append((r, np.hstack([jr[:, fidx], jw]), jp))
        return out

    def cost(blocks):
        return float(sum(r @ r for r, _, _ in blocks))

    x = x0.copy()
    blocks = evaluate(x)
    f = cost(blocks)
    lam = 1e-4
    for _ in range(max_iter):
        system = _normal_equations(blocks)
        while True:
            step = _damped_step(*system, lam)
            if step is not None:
                trial = evaluate(x + step)
                ft = cost(trial)
                if ft <= f:
                    break
            lam *= 10.0
            if lam > 1e8:
                step = None
                break
        if step is None:
            break
        x = x + step
        blocks, f_old, f = trial, f, ft
        lam = max(lam / 10.0, 1e-9)
        if f_old - f <= tol * f_old:
            break
    if not np.all(np.isfinite(x)):
        raise CalibrationError("the bowed-board refinement did not converge (non-finite values)")
    r = np.concatenate([b[0] for b in blocks])
    th, poses, warp = unpack(x)
    out = replace_theta(calib, th)
    pve, off = [], 0
    for p in pairs:
        m = len(p.ids)
        e = r[off : off + 4 * m].reshape(2, m, 2)
        pve.append([float(np.sqrt(np.mean(np.sum(e[v] ** 2, axis=1)))) for v in range(2)])
        off += 4 * m
    rms = float(np.sqrt(np.sum(r**2) / (len(r) / 2)))
    rv = tuple(poses[k, :3].copy() for k in range(n))
    tv = tuple(poses[k, 3:].copy() for k in range(n))
    return out, rv, tv, (float(warp[0]), float(warp[1])), np.asarray(pve, float), rms


def _normal_equations(blocks):
    """JᵀJ and Jᵀr in blocks: global (ng, ng), global-pose (n, ng, 6), pose (n, 6, 6); their
    column scales (Jacobi)."""
    Hgg = sum(jg.T @ jg for _, jg, _ in blocks)
    Hgp = np.stack([jg.T @ jp for _, jg, jp in blocks])
    Hpp = np.stack([jp.T @ jp for _, _, jp in blocks])
    gg = sum(jg.T @ r for r, jg, _ in blocks)
    gp = np.stack([jp.T @ r for r, _, jp in blocks])
    dg = np.sqrt(np.clip(np.diag(Hgg), 1e-300, None))
    dp = np.sqrt(np.clip(np.einsum("kii->ki", Hpp), 1e-300, None))
    return Hgg, Hgp, Hpp, gg, gp, dg, dp


def _damped_step(Hgg, Hgp, Hpp, gg, gp, dg, dp, lam):
    """The Levenberg–Marquardt step (global, then poses, as x orders them) with the poses
    eliminated (Schur complement: a system of the global parameters only), or None."""
    Ag = Hgg / np.outer(dg, dg) + lam * np.eye(len(dg))
    Bk = Hgp / (dg[None, :, None] * dp[:, None, :])
    Ck = Hpp / (dp[:, :, None] * dp[:, None, :]) + lam * np.eye(6)[None]
    bg, bp = gg / dg, gp / dp
    try:
        Ci_Bt = np.linalg.solve(Ck, np.transpose(Bk, (0, 2, 1)))  # (n, 6, ng)
        Ci_b = np.linalg.solve(Ck, bp[..., None])[..., 0]  # (n, 6)
        S = Ag - np.einsum("kgi,kih->gh", Bk, Ci_Bt)
        rhs = bg - np.einsum("kgi,ki->g", Bk, Ci_b)
        sg = -np.linalg.solve(S, rhs)
    except np.linalg.LinAlgError:
        return None
    sp = -Ci_b - np.einsum("kig,g->ki", Ci_Bt, sg)
    step = np.concatenate([sg / dg, (sp / dp).ravel()])
    return step if np.all(np.isfinite(step)) else None


def replace_theta(calib, theta):
    """*calib* at rig parameters *theta*, E and F recomputed."""
    return with_theta(calib, theta).with_essential()


def warp_std(result) -> tuple[float, float] | None:
    """The σ (mm) of the bow (kx, ky) of a CalibrationResult solved with it, from the same
    covariance as the rig's (board poses eliminated, κ applied); None without a bow."""
    from stereorig.core.calibrate.covariance import rig_information

    info = rig_information(result)
    A = info.augmented
    if A is None:
        return None
    f = np.concatenate([info.free, [True, True]])
    S = A[np.ix_(f, f)]
    scale = np.sqrt(np.clip(np.diag(S), 1e-300, None))
    try:
        cov = np.linalg.inv(S / np.outer(scale, scale)) / np.outer(scale, scale)
    except np.linalg.LinAlgError:
        return (float("nan"), float("nan"))
    v = np.diag(cov)[-2:] * info.sigma2 * info.inflation
    return tuple(float(np.sqrt(x)) if x >= 0 else float("nan") for x in v)


def advice(warp, std=None, units: str = "mm") -> str:
    """The bow in words, and whether it is fine ("" without a bow): "board bow 0.17 mm (how far
    the board's middle stands out of the plane of its edges, ± 0.03 mm): flat enough, below
    0.3 mm"; above LARGE_MM, what to do ("glue …"). "board bow kx -0.04 mm, ky +0.17 mm (σ 0.036
    / 0.027 mm)" left a technician to guess whether that was fine."""
    if warp is None:
        return ""
    k = int(np.argmax(np.abs(warp)))  # the larger of kx, ky: the one that says how flat it is
    bow = abs(float(warp[k]))
    s = ""
    if std is not None and np.isfinite(std[k]):
        s = f", ± {std[k]:.2g} {units}"
    text = f"board bow {bow:.2f} {units} (how far the board's middle stands out of the plane of its edges{s})"
    if bow > LARGE_MM:
        return text + (
            f": not flat (fine below {LARGE_MM:g} mm); the solve models it, but a print that bows "
            f"this much moves with temperature and humidity: {ADVICE}"
        )
    return text + f": flat enough, below {LARGE_MM:g} mm"
