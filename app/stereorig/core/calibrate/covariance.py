"""The stereo calibration's covariance, and the depth uncertainty it predicts.

OpenCV's stereoCalibrate returns no covariance. This module rebuilds the Jacobian of the same
least-squares problem at the solution — every corner in both views as a function of the two
cameras' intrinsics and distortion, the relative pose (R, T) and the board's pose per pair —
from the lens model's analytic derivatives (cv2.projectPoints, cv2.fisheye.projectPoints; see
``core.lens``) and cv2.composeRT's, and takes
Cov = κ σ² (JᵀJ)⁻¹ with σ² the residual variance (Gauss–Markov; as mrcal does) and κ ≥ 1 what
the residuals' correlation within a board adds (see :func:`board_inflation`). The parameters the
options fixed are left out.

:func:`depth_sigma_pct` propagates that covariance to depth: fixed raw pixel pairs, seen at a
distance through the calibration, triangulated through a calibration whose parameters move;
the linearised σ of the relative depth error, RMS over a grid across the view. It only knows
the noise the residuals show: a lens the model fits badly or a board that is not flat make it
optimistic, which is what cross-validation is for."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from stereorig.core import lens

N_INTR = 4  # fx, fy, cx, cy
GRID = 7  # points across the view per distance


@dataclass(frozen=True)
class CalibrationCovariance:
    """Covariance of the rig parameters θ = [left: fx fy cx cy dist…, right: …, rvec(3), T(3)]
    (board poses marginalised out); ``free`` marks the entries the calibration estimated."""

    theta: np.ndarray
    cov: np.ndarray  # (P, P) over all of theta; rows/cols of fixed entries are zero
    n_dist: int
    sigma_px: float  # residual σ the covariance is scaled by
    dof: int
    inflation: float = 1.0  # κ: the variance factor for residuals correlated within a board

    def std(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.cov), 0, None))


def _free_mask(n_dist: int, options: dict) -> np.ndarray:
    cam = np.ones(N_INTR + n_dist, bool)
    if options.get("fix_principal_point"):
        cam[2:4] = False
    if options.get("model") == "fisheye":
        pass  # k1..k4 are all estimated
    elif not options.get("tangential", True):
        cam[N_INTR + 2 : N_INTR + 4] = False
    if options.get("model") == "radial2" and n_dist >= 5:
        cam[N_INTR + 4] = False
    return np.concatenate([cam, cam, np.ones(6, bool)])


def rig_theta(calib) -> np.ndarray:
    out = []
    for cam in (calib.left, calib.right):
        out += [cam.fx, cam.fy, cam.cx, cam.cy, *np.asarray(cam.D, float).ravel()]
    rv, _ = cv2.Rodrigues(np.asarray(calib.R, float))
    out += [*rv.ravel(), *np.asarray(calib.T, float).ravel()]
    return np.asarray(out, float)


def with_theta(calib, theta: np.ndarray):
    """*calib* with its rig parameters replaced by *theta* (see CalibrationCovariance)."""
    n = (len(theta) - 6) // 2
    nd = n - N_INTR

    def cam(t, old):
        K = np.array([[t[0], 0, t[2]], [0, t[1], t[3]], [0, 0, 1]], float)
        return replace(old, K=K, D=np.asarray(t[N_INTR:], float).reshape(1, nd))

    R, _ = cv2.Rodrigues(np.asarray(theta[2 * n : 2 * n + 3], float))
    return replace(
        calib,
        left=cam(theta[:n], calib.left),
        right=cam(theta[n : 2 * n], calib.right),
        R=R,
        T=np.asarray(theta[2 * n + 3 :], float).reshape(3, 1),
        E=None,
        F=None,
    )


def view_rays(calib, n: int = GRID, margin: float = 0.15) -> np.ndarray:
    """Unit-depth rays (N, 3) of a grid over the left camera's image (central part)."""
    w, h = calib.image_size
    us = np.linspace(margin * w, (1 - margin) * w, n)
    vs = np.linspace(margin * h, (1 - margin) * h, n)
    px = np.array([(u, v) for v in vs for u in us], np.float64)
    xy = lens.normalize(calib.left, px)
    return np.column_stack([xy, np.ones(len(xy))])


def project_both(calib, pts_mm: np.ndarray):
    """Raw pixels of left-camera points in both views, and which land inside both images."""
    w, h = calib.image_size
    pl = lens.project(calib.left, pts_mm)
    rv, _ = cv2.Rodrigues(np.asarray(calib.R, float))
    pr = lens.project(calib.right, pts_mm, rv, np.asarray(calib.T, float).reshape(3))
    inside = np.all((pl >= 0) & (pl < (w, h)) & (pr >= 0) & (pr < (w, h)), axis=1)
    return pl, pr, inside


def triangulate_depth(calib, pl: np.ndarray, pr: np.ndarray) -> np.ndarray:
    """Depth (mm, left camera frame) of raw pixel pairs through *calib*."""
    nl = lens.normalize(calib.left, pl)
    nr = lens.normalize(calib.right, pr)
    P1 = np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = np.hstack([np.asarray(calib.R, float), np.asarray(calib.T, float).reshape(3, 1)])
    X = cv2.triangulatePoints(P1, P2, nl.T.astype(np.float64), nr.T.astype(np.float64))
    return X[2] / X[3]


def _pose_rows(c, pts, rv, tv, k, ni, n_rig, n_cols):
    """Jacobian rows (4·m, n_cols) of board pose *k*'s m corners in both views, and the
    projections (left, right) of *pts*."""
    m = len(pts)
    rvR, _ = cv2.Rodrigues(np.asarray(c.R, float))
    T = np.asarray(c.T, float).reshape(3, 1)
    rows = np.zeros((4 * m, n_cols))
    pl, jl = lens.project(c.left, pts, rv, tv, jacobian=True)
    rows[: 2 * m, n_rig + 6 * k : n_rig + 6 * k + 6] = jl[:, :6]
    rows[: 2 * m, :ni] = jl[:, 6 : 6 + ni]
    r3, t3, dr3dr1, dr3dt1, dr3dr2, dr3dt2, dt3dr1, dt3dt1, dt3dr2, dt3dt2 = cv2.composeRT(
        np.asarray(rv, float).reshape(3, 1), np.asarray(tv, float).reshape(3, 1), rvR, T
    )
    pr, jr = lens.project(c.right, pts, r3, t3, jacobian=True)
    jr_r, jr_t = jr[:, :3], jr[:, 3:6]
    rows[2 * m :, n_rig + 6 * k : n_rig + 6 * k + 3] = jr_r @ dr3dr1 + jr_t @ dt3dr1
    rows[2 * m :, n_rig + 6 * k + 3 : n_rig + 6 * k + 6] = jr_r @ dr3dt1 + jr_t @ dt3dt1
    rows[2 * m :, ni : 2 * ni] = jr[:, 6 : 6 + ni]
    rows[2 * m :, 2 * ni : 2 * ni + 3] = jr_r @ dr3dr2 + jr_t @ dt3dr2
    rows[2 * m :, 2 * ni + 3 : 2 * ni + 6] = jr_t @ dt3dt2
    return rows, pl.reshape(-1, 2), pr.reshape(-1, 2)


def visible_corners(calib, pts, rv, tv, margin: float = 2.0) -> np.ndarray:
    """Which of a board pose's corners land inside both images (and in front of both cameras)."""
    w, h = calib.image_size
    R, _ = cv2.Rodrigues(np.asarray(rv, float))
    X = pts @ R.T + np.asarray(tv, float).reshape(1, 3)
    Xr = X @ np.asarray(calib.R, float).T + np.asarray(calib.T, float).reshape(1, 3)
    ok = (X[:, 2] > 0) & (Xr[:, 2] > 0)
    _, pl, pr = _pose_rows(calib, pts, rv, tv, 0, 0, 0, 6)
    lim = np.array([w - margin, h - margin])
    ok &= np.all((pl >= margin) & (pl <= lim), axis=1) & np.all((pr >= margin) & (pr <= lim), axis=1)
    return ok


@dataclass(frozen=True)
class RigInformation:
    """The information matrix of the rig parameters with the board poses eliminated (Schur
    complement, pose by pose), and what it needs to take more poses."""

    info: np.ndarray  # (n_rig, n_rig) over the free rig parameters' columns (fixed ones zero)
    free: np.ndarray  # (n_rig,) bool
    sigma2: float
    dof: int
    n_dist: int
    aspect: tuple  # (left fy/fx, right fy/fx) when the aspect ratio was fixed, else ()
    inflation: float = 1.0  # κ (board_inflation); hypothetical poses are taken at it too
    augmented: np.ndarray | None = None  # with a bowed board: over the rig and (kx, ky), poses out


def _reduced(rows, n_rig, free, aspect, ni):
    """A pose's Jacobian rows over the rig parameters with the pose's own directions projected
    out (J̃ = Jr − Jp (JpᵀJp)⁺ JpᵀJr): J̃ᵀJ̃ is the Schur complement, J̃ᵀr the pose's score."""
    J = rows.copy()
    for base, a in zip((0, ni), aspect):
        J[:, base] += a * J[:, base + 1]
    Jr, Jp = J[:, :n_rig] * free, J[:, n_rig:]
    return Jr - Jp @ (np.linalg.pinv(Jp.T @ Jp) @ (Jp.T @ Jr))


def _schur(rows, n_rig, free, aspect, ni):
    Jt = _reduced(rows, n_rig, free, aspect, ni)
    return Jt.T @ Jt


def board_inflation(info: np.ndarray, scores: list, infos: list, free: np.ndarray, sigma2: float) -> float:
    """κ = max(1, Σ_b s_bᵀ A⁻¹ s_b / (σ² (P − Σ_b tr((A⁻¹A_b)²)))): the boards' scores
    s_b = J̃_bᵀ r_b (their pull on the P free rig parameters, A_b = J̃_bᵀJ̃_b their information,
    A = Σ A_b) against what independent corner noise of variance σ² gives. That expectation is
    not σ²P: at the solution the scores sum to zero, which takes each board's leverage
    tr((A⁻¹A_b)²) off (0.2 of P on the real sets, 0.3-0.4 on their halves). It is the trace form
    of the cluster-robust (sandwich) covariance with the boards as clusters, A⁻¹ (Σ s_b s_bᵀ) A⁻¹,
    kept scalar because a capture has fewer boards than rig parameters. Residuals that repeat
    within a board (a board that is not flat, a lens the model misfits, a corner bias, a camera
    that moved) make it large; see docs/accuracy.md, *Confidence*, for the figures."""
    f = free.astype(bool)
    if not scores or sigma2 <= 0 or not f.any():
        return 1.0
    A = info[np.ix_(f, f)]
    scale = np.sqrt(np.clip(np.diag(A), 1e-300, None))
    Ai = np.linalg.pinv(A / np.outer(scale, scale))
    q = sum(float((s[f] / scale) @ Ai @ (s[f] / scale)) for s in scores)
    lever = 0.0
    for Ab in infos:
        M = Ai @ (Ab[np.ix_(f, f)] / np.outer(scale, scale))
        lever += float(np.sum(M * M.T))  # tr(M²)
    expected = sigma2 * (int(f.sum()) - lever)
    k = q / expected if expected > 0 else float("nan")
    return float(max(1.0, k)) if np.isfinite(k) else 1.0


def rig_information(result) -> RigInformation:
    """The rig parameters' information at a CalibrationResult's solution."""
    c = result.calibration
    obj = result.observations.board.object_points().astype(np.float64)
    n_dist = np.asarray(c.left.D).size
    ni = N_INTR + n_dist
    n_rig = 2 * ni + 6
    opts = c.options or {}
    free = _free_mask(n_dist, opts).astype(float)
    aspect = ()
    if opts.get("fix_aspect_ratio"):  # fy = a·fx: one parameter per camera
        aspect = (c.left.fy / c.left.fx, c.right.fy / c.right.fx)
        free[1] = free[ni + 1] = 0.0
    # a bowed board (board_warp): its two parameters are rig parameters too, eliminated after
    # the poses (Schur complement); ``augmented`` keeps the information over both for their σ
    warp = getattr(result, "board_warp", None)
    nw = 0 if warp is None else 2
    if nw:
        from stereorig.core.calibrate.board_warp import pose_blocks, warp_basis, warped_points

        obj, basis = warped_points(result.observations.board, warp), warp_basis(result.observations.board)
    fa = np.concatenate([free, np.ones(nw)])
    info = np.zeros((n_rig + nw, n_rig + nw))
    ssr, n_res, scores, infos = 0.0, 0, [], []
    for p, rv, tv in zip(result.used_pairs(), result.rvecs, result.tvecs):
        if nw:
            jr, jw, jp, pl, pr = pose_blocks(c, obj[p.ids], basis[p.ids], rv, tv, ni)
            rows = np.hstack([jr, jw, jp])
        else:
            rows, pl, pr = _pose_rows(c, obj[p.ids], rv, tv, 0, ni, n_rig, n_rig + 6)
        Jt = _reduced(rows, n_rig + nw, fa, aspect, ni)
        infos.append(Jt.T @ Jt)
        info += infos[-1]
        r = np.concatenate([(p.left - pl).ravel(), (p.right - pr).ravel()])
        scores.append(Jt.T @ r)
        ssr, n_res = ssr + float(r @ r), n_res + len(r)
    dof = max(1, n_res - int(fa.sum()) - 6 * len(result.used_pairs()))
    sigma2 = ssr / dof
    kappa = board_inflation(info, scores, infos, fa, sigma2)
    augmented = None
    if nw:
        augmented = info
        A, B, C = info[:n_rig, :n_rig], info[:n_rig, n_rig:], info[n_rig:, n_rig:]
        info = A - B @ np.linalg.pinv(C) @ B.T
    return RigInformation(info, free.astype(bool), sigma2, dof, n_dist, aspect, kappa, augmented)


def with_poses(result, information: RigInformation, poses) -> RigInformation:
    """*information* with hypothetical further board poses [(rvec, tvec), ...] of *result*'s
    board (their corners inside both views), at the real residual σ."""
    c = result.calibration
    obj = result.observations.board.object_points().astype(np.float64)
    ni = N_INTR + information.n_dist
    n_rig = 2 * ni + 6
    info = information.info.copy()
    for rv, tv in poses:
        ok = visible_corners(c, obj, rv, tv)
        if ok.sum() < 4:
            continue
        rows, _, _ = _pose_rows(c, obj[ok], rv, tv, 0, ni, n_rig, n_rig + 6)
        info += _schur(rows, n_rig, information.free.astype(float), information.aspect, ni)
    return replace(information, info=info)


def covariance_from(result, information: RigInformation) -> CalibrationCovariance:
    ni = N_INTR + information.n_dist
    f = information.free
    S = information.info[np.ix_(f, f)]
    # normalise: focal lengths in px and rotations in rad differ by 10⁶
    scale = np.sqrt(np.clip(np.diag(S), 1e-300, None))
    Sn = S / np.outer(scale, scale)
    if np.linalg.eigvalsh(Sn).min() < 1e-12 * len(Sn):
        # a free parameter the poses do not determine: its variance is unbounded, not the 0
        # that pinv would give; every σ derived from this is unknown
        cov = np.full(information.info.shape, np.nan)
    else:
        cov = np.zeros(information.info.shape)
        cov[np.ix_(f, f)] = (
            np.linalg.inv(Sn) / np.outer(scale, scale) * information.sigma2 * information.inflation
        )
        for base, a in zip((0, ni), information.aspect):
            cov[base + 1, :] = a * cov[base, :]
            cov[:, base + 1] = a * cov[:, base]
    return CalibrationCovariance(
        rig_theta(result.calibration),
        cov,
        information.n_dist,
        float(np.sqrt(information.sigma2)),
        information.dof,
        information.inflation,
    )


def calibration_covariance(result, extra_poses=()) -> CalibrationCovariance:
    """The covariance of a CalibrationResult's rig parameters at its solution. *extra_poses*
    [(rvec, tvec), ...]: hypothetical further board poses, at the residual σ of the real ones —
    what one more pose of that kind would give."""
    info = rig_information(result)
    if extra_poses:
        info = with_poses(result, info, extra_poses)
    return covariance_from(result, info)


def intrinsic_std(result) -> dict:
    """Standard deviations of both cameras' intrinsics ("left.fx", …, "right.k4") from the
    covariance (for cv2.fisheye, which reports none)."""
    c = result.calibration
    names = ["fx", "fy", "cx", "cy"] + [f"k{i + 1}" for i in range(np.asarray(c.left.D).size)]
    std = calibration_covariance(result).std()
    n = len(names)
    out = {}
    for k, side in enumerate(("left", "right")):
        for i, name in enumerate(names):
            v = float(std[k * n + i])
            if np.isfinite(v) and v > 0:
                out[f"{side}.{name}"] = v
    return out


def depth_sensitivity(calib, z_m: float, rays: np.ndarray, step: np.ndarray):
    """d(relative depth error)/dθ (N points, P params) at distance *z_m*, by central differences."""
    theta = rig_theta(calib)
    pts = rays * (1000.0 * z_m)
    pl, pr, inside = project_both(calib, pts)
    pl, pr = pl[inside], pr[inside]
    G = np.zeros((len(pl), len(theta)))
    for j, h in enumerate(step):
        if h == 0:
            continue
        t1, t2 = theta.copy(), theta.copy()
        t1[j] += h
        t2[j] -= h
        z1 = triangulate_depth(with_theta(calib, t1), pl, pr)
        z2 = triangulate_depth(with_theta(calib, t2), pl, pr)
        G[:, j] = (z1 - z2) / (2 * h * 1000.0 * z_m)
    return G


def sensitivity_steps(cov: CalibrationCovariance) -> np.ndarray:
    """Finite-difference steps for depth_sensitivity: half a σ of each estimated parameter."""
    d = np.nan_to_num(np.diag(cov.cov), nan=0.0)
    return np.where(d > 0, np.maximum(1e-6, 0.5 * np.sqrt(np.clip(d, 0, None))), 0.0)


def depth_sigma_pct(cov: CalibrationCovariance, calib, z_m: float, G: np.ndarray | None = None) -> float:
    """The relative depth σ (%) the covariance predicts at *z_m*: RMS over a grid across the
    view (*G*: depth_sensitivity's result, when already computed for this calibration and z)."""
    if G is None:
        G = depth_sensitivity(calib, z_m, view_rays(calib), sensitivity_steps(cov))
    if not len(G):
        return float("nan")
    if not np.all(np.isfinite(cov.cov)):
        return float("nan")
    var = np.einsum("ij,jk,ik->i", G, cov.cov, G)
    return float(100.0 * np.sqrt(np.mean(np.clip(var, 0, None))))


def depth_sigma_per_point(cov: CalibrationCovariance, G: np.ndarray) -> np.ndarray:
    """The relative depth σ (%) the covariance predicts at each point of *G* (depth_sensitivity's
    rows): depth_sigma_pct's RMS is over these; NaN throughout when a σ is unknown."""
    if not np.all(np.isfinite(cov.cov)):
        return np.full(len(G), np.nan)
    var = np.einsum("ij,jk,ik->i", G, cov.cov, G)
    return 100.0 * np.sqrt(np.clip(var, 0, None))
