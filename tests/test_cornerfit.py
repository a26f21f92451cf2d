"""The corner model fit (core/calibrate/cornerfit.py) on boards whose corners are known exactly:
an affine-skewed chessboard rendered at 8x supersampling and blurred, its corners at arbitrary
fractions of a pixel."""

import cv2
import numpy as np
import pytest

from stereorig.core.calibrate.cornerfit import fit_corner_model, fit_radii

COLS, ROWS = 5, 4  # inner corners


def render(offset, A, square=22.0, size=(200, 160), blur=1.0, ss=8, noise=0.0, seed=0):
    """A chessboard x = offset + A @ (board coords in squares), as a camera would see it (the
    pixel's area, a Gaussian blur of σ *blur* px), and its inner corners' true positions."""
    w, h = size
    ys, xs = np.mgrid[0 : h * ss, 0 : w * ss]
    px = np.stack([(xs + 0.5) / ss - 0.5, (ys + 0.5) / ss - 0.5], -1) - offset
    G = np.linalg.inv(A) / square  # d(board coordinates, in squares)/d(pixel)
    uv = px @ G.T
    # each square wave (-1)^floor(u) antialiased across its lines over a sample's footprint (a
    # point-sampled edge would sit on the 1/ss px grid of the samples and bias every corner)
    wave = []
    for k in range(2):
        grad = np.linalg.norm(G[k])
        half = 0.5 / ss * (np.abs(G[k, 0]) + np.abs(G[k, 1])) / grad
        line = np.floor(uv[..., k] + 0.5)
        d = (uv[..., k] - line) / grad  # px to the nearest line
        wave.append(np.where(line % 2 == 0, 1.0, -1.0) * np.clip(d / half, -1, 1))
    inside = (uv[..., 0] > -1) & (uv[..., 0] < COLS) & (uv[..., 1] > -1) & (uv[..., 1] < ROWS)
    img = np.where(inside, 125.0 - 85.0 * wave[0] * wave[1], 128.0)
    img = cv2.GaussianBlur(img, (0, 0), blur * ss)  # the lens's blur, before the pixels integrate
    img = img.reshape(h, ss, w, ss).mean(axis=(1, 3))
    if noise:
        img = img + np.random.default_rng(seed).normal(0, noise, img.shape)
    g = np.mgrid[0:ROWS, 0:COLS][::-1].reshape(2, -1).T.astype(float)  # (col, row), row-major
    truth = offset + (g * square) @ A.T
    return img, truth


@pytest.mark.slow
@pytest.mark.parametrize("skew", [0.0, 0.35])
def test_noise_free_corners_are_found_to_a_few_thousandths_of_a_pixel(skew):
    rng = np.random.default_rng(1)
    errs = []
    for _ in range(4):
        offset = np.array([40.0, 35.0]) + rng.uniform(0, 1, 2)  # any fraction of a pixel
        A = (
            np.array([[1.0, skew], [0.1, 0.9]])
            @ cv2.Rodrigues(np.array([0, 0, rng.uniform(-0.3, 0.3)]))[0][:2, :2]
        )
        img, truth = render(offset, A)
        start = truth + rng.uniform(-0.25, 0.25, truth.shape)  # further off than cornerSubPix leaves it
        errs.append(fit_corner_model(img, start, COLS) - truth)
    e = np.concatenate(errs)
    # measured: 0.0001 px RMS (skew 0), 0.0010 px (skew 0.35: the erf product is not the blurred
    # image of edges that cross obliquely, but both are symmetric about the corner); cv2.cornerSubPix
    # 0.013 and 0.012 px on the same images (pixel locking)
    assert np.sqrt(np.mean(e**2)) < 0.003
    assert np.abs(e).max() < 0.006


@pytest.mark.slow
def test_on_noisy_corners_the_fit_beats_cornersubpix():
    rng = np.random.default_rng(2)
    ours, subpix = [], []
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)
    for seed in range(6):
        offset = np.array([40.0, 35.0]) + rng.uniform(0, 1, 2)
        img, truth = render(offset, np.array([[1.0, 0.2], [0.0, 0.95]]), noise=3.0, seed=seed)
        start = cv2.cornerSubPix(
            img.astype(np.float32), truth.astype(np.float32).reshape(-1, 1, 2).copy(), (7, 7), (-1, -1), crit
        ).reshape(-1, 2)
        subpix.append(start - truth)
        ours.append(fit_corner_model(img, start, COLS) - truth)

    def rms(e):
        return float(np.sqrt(np.mean(np.concatenate(e) ** 2)))

    # measured: 0.0077 px against cornerSubPix's 0.026 px (σ 3 grey levels, contrast 170)
    assert rms(ours) < 0.5 * rms(subpix)


def test_a_corner_the_model_cannot_fit_keeps_its_start():
    img, truth = render(np.array([40.3, 35.7]), np.eye(2), noise=2.0)
    img[:, 90:] = 128.0 + np.random.default_rng(3).normal(0, 2.0, img[:, 90:].shape)
    start = truth + 0.05  # as cornerSubPix would leave them
    out = fit_corner_model(img, start, COLS)
    assert np.all(np.isfinite(out))
    gone = truth[:, 0] > 90  # the board's right part is gone: no edges left to fit
    assert np.array_equal(out[gone], start[gone])
    far = truth[:, 0] < 90 - 15  # their disks do not reach the blank part
    assert np.all(np.hypot(*(out[far] - start[far]).T) > 0)
    assert np.sqrt(np.mean((out[far] - truth[far]) ** 2)) < 0.02


def test_the_disk_stays_inside_the_corners_own_square():
    g = np.mgrid[0:ROWS, 0:COLS][::-1].reshape(2, -1).T.astype(float)
    corners = np.array([40.0, 35.0]) + g * (22.0, 11.0)  # rows 11 px apart
    # 0.6 x the 11 px to the next row's line, not 0.6 x the 22 px along the rows
    assert np.allclose(fit_radii(corners, COLS), 0.6 * 11.0, atol=0.05)


def test_the_cross_keeps_a_charuco_squares_marker_out_of_the_fit():
    """ChArUco: each white square holds a marker (here a black square 0.2-0.8 of it, blurred as
    the board is). Fitted on its disk, a corner is pulled by the marker's edges; on the cross of
    pixels within 0.12 square of its two grid lines (boards/charuco.py) it is not."""
    from stereorig.core.calibrate.cornerfit import fit_corners

    square = 22.0
    rng = np.random.default_rng(4)
    offset = np.array([40.0, 35.0]) + rng.uniform(0, 1, 2)
    img, truth = render(offset, np.eye(2), square=square, blur=1.0)
    ss = 8
    ys, xs = np.mgrid[0 : 160 * ss, 0 : 200 * ss]
    u = ((xs + 0.5) / ss - 0.5 - offset[0]) / square + 1  # in squares from the pattern's corner
    v = ((ys + 0.5) / ss - 0.5 - offset[1]) / square + 1
    fu, fv = u - np.floor(u), v - np.floor(v)
    white = ((np.floor(u) + np.floor(v)) % 2 == 1) & (u > 0) & (u < COLS + 1) & (v > 0) & (v < ROWS + 1)
    marker = white & (fu > 0.2) & (fu < 0.8) & (fv > 0.2) & (fv < 0.8)
    m = (
        cv2.GaussianBlur(marker.astype(np.float64), (0, 0), 1.0 * ss)
        .reshape(160, ss, 200, ss)
        .mean(axis=(1, 3))
    )
    # the render's white is 210, its black 40: paint the markers black
    img = img - m * np.clip(img - 40.0, 0, None)
    start = truth + rng.uniform(-0.3, 0.3, truth.shape)
    dirs = (np.tile([square, 0.0], (len(truth), 1)), np.tile([0.0, square], (len(truth), 1)))
    disk, _ = fit_corners(img, start, directions=dirs, max_shift=1.5)
    cross, ok = fit_corners(img, start, directions=dirs, max_shift=1.5, cross=np.full(len(truth), 0.12))
    assert ok.all()
    e_disk = float(np.sqrt(np.mean((disk - truth) ** 2)))
    e_cross = float(np.sqrt(np.mean((cross - truth) ** 2)))
    # measured: 0.006 px on the cross, 0.169 px on the disk
    assert e_cross < 0.015 and e_cross < 0.25 * e_disk
