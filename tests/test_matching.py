import json

import cv2
import numpy as np
import pytest

from stereorig.core.acquire.synthetic import SyntheticRig
from stereorig.core.depth.matching import (
    Matcher,
    MatcherParams,
    bad_pixel_rate,
    fill_holes,
    lr_check,
    preset,
    presets,
    round_disparities,
)
from stereorig.core.errors import FormatError, MatcherError
from stereorig.core.io import read_middlebury_calib, read_pfm
from stereorig.core.rectification import RectifyMaps


@pytest.mark.parametrize(
    "kw, words",
    [
        ({"num_disparities": 50}, "multiple of 16"),
        ({"block_size": 4}, "odd"),
        ({"algorithm": "bm", "block_size": 3}, "between 5 and 255"),
        ({"p1": 100, "p2": 50}, "P1 < P2"),
        ({"mode": "fastest"}, "unknown SGBM mode"),
        ({"uniqueness_ratio": 150}, "percentage"),
        ({"scale": 2.0}, "scale"),
    ],
)
def test_params_validate_themselves(kw, words):
    with pytest.raises(MatcherError, match=words):
        MatcherParams(**kw)


def test_presets_and_settings_file(tmp_path):
    assert set(presets()) == {"fast", "balanced", "quality"}
    q = preset("quality", num_disparities=96)
    assert q.num_disparities == 96 and q.lr_check and q.fill_holes
    q.save(tmp_path / "m.json")
    assert MatcherParams.load(tmp_path / "m.json") == q
    (tmp_path / "bad.json").write_text(json.dumps({"version": 1, "matcher": {"warp": 9}}))
    with pytest.raises(MatcherError, match="unknown matcher parameter"):
        MatcherParams.load(tmp_path / "bad.json")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(FormatError):
        MatcherParams.load(tmp_path / "junk.json")
    with pytest.raises(MatcherError, match="unknown preset"):
        preset("ultra")
    assert round_disparities(70) == 80


@pytest.fixture(scope="module")
def rectified_synthetic():
    rig = SyntheticRig(width=640, height=480, noise_sigma=1.0)
    calib = rig.true_calibration()
    maps = RectifyMaps.from_calibration(calib)
    f = rig.read()
    rl, rr = maps.rectify(f.left, f.right)
    # true disparity of the rectified left view, from the truth depth through the rectification
    ld = f.truth_depth[0]
    g = maps.geometry
    mx, my = cv2.convertMaps(maps.left[0], maps.left[1], cv2.CV_32FC1)
    z_raw = cv2.remap(ld, mx, my, cv2.INTER_NEAREST)
    h, w = z_raw.shape
    ys, xs = np.mgrid[0:h, 0:w]
    # rectified-frame depth differs from raw depth by R1 (tiny here); d = f*B/Z_rect
    ray = np.stack(
        [(xs - g.P1[0, 2]) / g.P1[0, 0], (ys - g.P1[1, 2]) / g.P1[1, 1], np.ones_like(xs, float)], -1
    )
    raw_dir = ray @ g.R1  # R1^T applied to each ray
    z_rect = z_raw / raw_dir[..., 2]
    gt = g.P1[0, 0] * g.baseline_mm / z_rect
    return rl, rr, gt.astype(np.float32)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fast", "balanced", "quality"])
def test_disparity_matches_truth_on_synthetic(rectified_synthetic, name):
    rl, rr, gt = rectified_synthetic
    d = Matcher(preset(name, num_disparities=64)).compute(rl, rr)
    assert d.dtype == np.float32 and d.shape == gt.shape
    m = np.isfinite(d) & np.isfinite(gt)
    m[:, :70] = False  # left band without a match in the right view
    assert m.mean() > 0.6
    err = np.abs(d - gt)[m]
    # measured: median error 0.05-0.1 px, fewer than 3 % beyond 1 px
    assert np.median(err) < 0.2
    assert np.mean(err > 1.0) < 0.05


def test_lr_check_and_fill_holes():
    dl = np.full((1, 8), 5, np.float32)
    dr = np.array([[5, 5, 9, 5, 5, 5, 5, 5]], np.float32)
    out = lr_check(dl, dr, 1.0)
    assert np.isnan(out[0, :5]).all()  # x - 5 falls outside the right image
    assert np.isfinite(out[0, 5:7]).all()  # right view agrees
    assert np.isnan(out[0, 7])  # right view says 9 at x - 5 = 2: inconsistent
    d = np.array([[np.nan, 4, np.nan, np.nan, 9, np.nan]], np.float32)
    np.testing.assert_array_equal(fill_holes(d), [[4, 4, 4, 4, 9, 9]])
    assert np.isnan(fill_holes(np.full((1, 3), np.nan, np.float32))).all()


def test_half_resolution_option(rectified_synthetic):
    rl, rr, gt = rectified_synthetic
    d = Matcher(preset("fast", num_disparities=64, scale=0.5)).compute(rl, rr)
    assert d.shape == gt.shape
    m = np.isfinite(d) & np.isfinite(gt)
    m[:, :70] = False
    assert np.median(np.abs(d - gt)[m]) < 0.5


def test_at_half_resolution_the_colours_are_made_on_the_matched_pixels_and_equal_the_full_ones():
    """The pipeline colours the half-resolution disparity and keeps the colours at that size (a
    quarter of the work at 1280x720); enlarged, they are exactly what colouring the enlarged
    disparity gives, odd sizes too."""
    from stereorig.core.colour import colourise
    from stereorig.core.depth.pipeline import DepthPipeline

    for w, h, scale in ((321, 181, 0.5), (320, 240, 0.3)):
        src = SyntheticRig(width=w, height=h, paced=False)
        src.open()
        f = src.read()
        native = {}
        params = preset("fast", num_disparities=32, scale=scale)
        pipe = DepthPipeline(src.true_calibration(), params)
        r = pipe.process(f.left, f.right)
        assert r.colour.shape[:2] == r.matched[0].shape and r.colour.shape[1] < w
        big_colour = cv2.resize(r.colour, (w, h), interpolation=cv2.INTER_NEAREST)
        np.testing.assert_array_equal(big_colour, colourise(r.disparity, 0, 32))
        full = Matcher(params).compute(*r.matched, native=native, full_size=(w, h))
        assert native["disparity"].shape[1] < w
        assert r.matched_step == 1  # neither 321 -> 160 nor 320 -> 96 is an exact fraction
        np.testing.assert_array_equal(full, r.disparity)
        big = cv2.resize(native["disparity"], (w, h), interpolation=cv2.INTER_NEAREST)
        np.testing.assert_array_equal(big, full)


@pytest.mark.slow
@pytest.mark.parametrize("size", [(640, 360), (1280, 720)])
def test_the_live_rectification_equals_the_fixed_point_remap_within_two_grey_levels(size):
    """rectify_live resamples with float maps (BGRA for the colour view): faster here, and it
    differs from cv2.remap with the fixed-point maps by at most 2 grey levels (measured: max 2,
    mean 0.06-0.09, one pixel in 10^5 off by more than 1)."""
    src = SyntheticRig(width=size[0], height=size[1], paced=False)
    src.open()
    f = src.read()
    maps = RectifyMaps.from_calibration(src.true_calibration())
    rl, gl, gr = maps.rectify_live(f.left, f.right)
    ref_l, ref_r = maps.rectify(f.left, cv2.cvtColor(f.right, cv2.COLOR_BGR2GRAY))
    for got, ref in ((rl, ref_l), (gl, cv2.cvtColor(ref_l, cv2.COLOR_BGR2GRAY)), (gr, ref_r)):
        assert got.shape == ref.shape and got.dtype == np.uint8
        diff = np.abs(got.astype(int) - ref.astype(int))
        assert diff.max() <= 2 and diff.mean() < 0.15 and (diff > 1).mean() < 1e-4
    grey_l, grey_r = (cv2.cvtColor(v, cv2.COLOR_BGR2GRAY) for v in (f.left, f.right))
    g2l, g2l_grey, g2r = maps.rectify_live(grey_l, grey_r)  # grey cameras
    assert g2l.ndim == 2 and np.abs(g2l.astype(int) - gl).max() <= 2 and np.array_equal(g2r, gr)


@pytest.mark.slow
@pytest.mark.parametrize("size", [(1280, 720), (641, 361)])
def test_below_scale_1_the_live_loop_rectifies_straight_to_the_matched_size_and_matches_the_same(size):
    """Matching at scale 0.5, the live loop reduces the raw pair (INTER_AREA) and remaps at the
    small size instead of rectifying at full size and reducing (CPU ~13 -> ~1.5 ms at
    1280x720). The views are not shifted (phase correlation within 0.03 px; measured <= 0.023)
    and differ by interpolation blur only (mean 0.7-1.9 grey levels measured, 1280x720 and
    640x360); the disparities agree (median 0, 95th percentile 0.125 px, 0.07-0.23 % of the
    pixels > 1 px apart). The full-size views are made on demand and equal rectify_live's."""
    from stereorig.core.depth.pipeline import DepthPipeline

    src = SyntheticRig(width=size[0], height=size[1], paced=False)
    src.open()
    f = src.read()
    params = preset("fast", num_disparities=64, scale=0.5)
    pipe = DepthPipeline(src.true_calibration(), params)
    r = pipe.process(f.left, f.right)
    m = Matcher(params)
    work = m.work_size(size)
    assert r.view.shape[:2] == work[::-1] and r.matched[0].shape == work[::-1]
    assert r.full_views is None  # not made for the frame
    assert r.matched_step == (2 if size[0] % 2 == 0 else 1)  # 641 -> 320 is not an exact half
    rl, gl, gr = pipe.maps.rectify_live(f.left, f.right)
    assert np.array_equal(r.rect_left, rl) and np.array_equal(r.rect_right, gr)
    for got, full in ((r.matched[0], gl), (r.matched[1], gr)):
        ref = cv2.resize(full, work, interpolation=cv2.INTER_AREA)
        inner = (slice(40, -40), slice(40, -40))
        (dx, dy), _ = cv2.phaseCorrelate(got[inner].astype(np.float64), ref[inner].astype(np.float64))
        assert abs(dx) < 0.03 and abs(dy) < 0.03
        assert np.abs(got.astype(float) - ref).mean() < 2.5
    old = m.compute(gl, gr)  # rectified at full size, reduced by the matcher
    both = np.isfinite(old) & np.isfinite(r.disparity)
    assert abs(np.isfinite(old).mean() - np.isfinite(r.disparity).mean()) < 0.01
    e = np.abs(old - r.disparity)[both]
    assert np.median(e) == 0.0 and np.percentile(e, 95) <= 0.25 and (e > 1).mean() < 0.005
    with pytest.raises(MatcherError, match="matched size"):
        m.compute(gl, gr, full_size=size)  # full-size views announced as already reduced


def test_a_cloud_coloured_from_a_reduced_view_takes_each_point_from_the_pixel_that_holds_it():
    from stereorig.core.depth.pointcloud import make_cloud

    src = SyntheticRig(width=320, height=240, paced=False)
    src.open()
    f = src.read()
    params = preset("fast", num_disparities=32, scale=0.5)
    from stereorig.core.depth.pipeline import DepthPipeline

    pipe = DepthPipeline(src.true_calibration(), params)
    r = pipe.process(f.left, f.right)
    assert r.view.shape[:2] == (120, 160)
    doubled = np.repeat(np.repeat(r.view, 2, axis=0), 2, axis=1)
    for step in (1, 2, 3, 4):
        a = make_cloud(r.disparity, pipe.geometry, r.view, step=step)
        b = make_cloud(r.disparity, pipe.geometry, doubled, step=step)
        assert len(a.xyz) > 1000 and np.array_equal(a.rgb, b.rgb) and np.array_equal(a.xyz, b.xyz)
    # an odd size (not an exact half): the colour comes from the matched pixel the disparity
    # came from, as the nearest-neighbour enlargement of the view says
    src = SyntheticRig(width=321, height=241, paced=False)
    src.open()
    f = src.read()
    pipe = DepthPipeline(src.true_calibration(), params)
    r = pipe.process(f.left, f.right)
    assert r.view.shape[:2] == (120, 160) and r.matched_step == 1
    near = cv2.resize(r.view, (321, 241), interpolation=cv2.INTER_NEAREST)
    for step in (1, 2, 3):
        a = make_cloud(r.disparity, pipe.geometry, r.view, step=step)
        b = make_cloud(r.disparity, pipe.geometry, near, step=step)
        assert len(a.xyz) > 1000 and np.array_equal(a.rgb, b.rgb)


def test_middlebury_quality_beats_plain_sgbm(shared):
    scores = {}
    for scene in ("Adirondack", "Motorcycle", "Piano", "Playroom"):
        d = shared / "middlebury2014-quarter" / scene
        L, R = cv2.imread(str(d / "im0.png")), cv2.imread(str(d / "im1.png"))
        gt = read_pfm(d / "disp0GT.pfm")
        gt[~np.isfinite(gt)] = np.nan
        mask = cv2.imread(str(d / "mask0nocc.png"), 0) == 255
        nd = round_disparities(read_middlebury_calib(d / "calib.txt")["ndisp"])
        plain = (
            cv2.StereoSGBM_create(0, nd, 5, P1=8 * 3 * 25, P2=32 * 3 * 25).compute(L, R).astype(np.float32)
            / 16
        )
        plain[plain < 0] = np.nan
        ours = Matcher(preset("quality", num_disparities=nd)).compute(L, R)
        assert np.isfinite(ours[mask]).all()  # dense
        scores[scene] = (bad_pixel_rate(plain, gt, mask), bad_pixel_rate(ours, gt, mask))
    # measured bad-2.0 (% of non-occluded pixels, invalid = bad): plain 16.4/12.5/25.4/20.1;
    # quality 3.8/4.0/12.1/9.1 (mean 7.3); before the padding and the edge median 12.1/7.5/18.3/17.4
    # (13.8), with the padding alone 4.8/4.8/12.8/10.2 (8.1): each bound fails if either is undone
    bounds = {"Adirondack": 4.3, "Motorcycle": 4.4, "Piano": 12.6, "Playroom": 9.7}
    for scene, (p, q) in scores.items():
        assert q < bounds[scene] and q < p - 5, (scene, p, q)
    assert np.mean([q for _, q in scores.values()]) < 7.7


def _classic(shared, name):
    """Left, right, ground truth (NaN = unknown) and non-occluded mask of a classic scene. Cones
    has no mask file: a pixel is non-occluded when the right view's ground truth, where the left
    one sends it, agrees within 1 px (the usual occlusion test)."""
    d = shared / "middlebury-classic" / name
    L, R = cv2.imread(str(d / "imL.png")), cv2.imread(str(d / "imR.png"))
    if name == "Tsukuba":
        t = cv2.imread(str(d / "truedisp.pgm"), 0).astype(np.float32) / 16
        return L, R, np.where(t > 0, t, np.nan), cv2.imread(str(d / "nonocc.png"), 0) == 255, 16
    g2 = cv2.imread(str(d / "disp2.png"), 0).astype(np.float32) / 4
    g6 = cv2.imread(str(d / "disp6.png"), 0).astype(np.float32) / 4
    xr = np.rint(np.arange(g2.shape[1])[None, :] - g2).astype(int)
    back = np.take_along_axis(g6, np.clip(xr, 0, g2.shape[1] - 1), axis=1)
    nocc = (xr >= 0) & (g2 > 0) & (back > 0) & (np.abs(back - g2) <= 1.0)
    return L, R, np.where(g2 > 0, g2, np.nan), nocc, 64


@pytest.mark.parametrize(
    "name, bound, before",
    # measured bad-2.0: Cones 3.0 (before 5.9, padding alone 3.7), Tsukuba 2.07 (before 2.44,
    # padding alone 2.43: 16 disparities leave a band narrower than its 18-pixel unscored border)
    [("Cones", 3.4, 5.9), ("Tsukuba", 2.3, 2.44)],
)
def test_classic_middlebury_quality_held_out(shared, name, bound, before):
    """The classic scenes were not used to choose the quality preset's filters."""
    L, R, gt, mask, nd = _classic(shared, name)
    d = Matcher(preset("quality", num_disparities=nd)).compute(L, R)
    assert np.isfinite(d[mask]).all()
    assert bad_pixel_rate(d, gt, mask) < min(bound, before - 0.1)


def _textured_pair(shift=10, w=160, h=60, seed=3):
    rng = np.random.default_rng(seed)
    left = cv2.GaussianBlur(rng.integers(0, 256, (h, w + shift), dtype=np.uint8), (3, 3), 0)
    return left[:, :w].copy(), left[:, shift:].copy()  # x_right = x_left - shift


def test_pad_border_matches_the_leftmost_columns():
    left, right = _textured_pair(shift=10)
    base = dict(algorithm="sgbm", mode="hh", block_size=3, num_disparities=32, speckle_window_size=0)
    plain = Matcher(MatcherParams(**base)).compute(left, right)
    padded = Matcher(MatcherParams(**base, pad_border=True)).compute(left, right)
    assert np.isnan(plain[:, :32]).all()  # OpenCV: the first num_disparities columns
    band = padded[5:-5, 12:32]  # a match exists from x = 10 on
    assert np.isfinite(band).mean() > 0.95 and np.nanmedian(np.abs(band - 10)) < 0.25
    np.testing.assert_allclose(padded[5:-5, 40:], plain[5:-5, 40:], atol=0.5)
    # with the left-right check too (the right view is padded on its own side)
    lr = Matcher(MatcherParams(**base, pad_border=True, lr_check=True)).compute(left, right)
    assert np.isfinite(lr[5:-5, 12:-5]).mean() > 0.9


def test_edge_median_moves_a_fattened_edge_back_to_the_colour_edge():
    from stereorig.core.depth.edgemedian import edge_targets, weighted_median

    h, w = 40, 80
    guide = np.zeros((h, w, 3), np.uint8)
    guide[:, 40:] = (200, 180, 160)  # colour edge at x = 40
    truth = np.where(np.arange(w)[None, :] < 40, 10.0, 20.0) + 0.25 * np.arange(h)[:, None] / h
    fat = truth.astype(np.float32).copy()
    fat[:, 38:40] = 20.0  # the foreground spilled 2 px over the background
    fat[0, 0] = np.nan
    targets = edge_targets(fat)  # the 5x5 windows that span the jump at 37|38
    assert targets[:, 36:40].all() and not targets[:, 10:25].any()
    out = weighted_median(fat, guide, targets, 0, 32)
    assert np.isnan(out[0, 0])  # invalid stays invalid
    np.testing.assert_allclose(out[1:], truth[1:], atol=0.15)  # sub-pixel values kept
    np.testing.assert_array_equal(out[:, 10:25], fat[:, 10:25])  # not a target: untouched
    grey = weighted_median(fat, guide[..., 0], targets, 0, 32)
    np.testing.assert_allclose(grey[1:], truth[1:], atol=0.15)
    with pytest.raises(ValueError, match="size"):
        weighted_median(fat, guide[:10], targets, 0, 32)


def test_quality_filters_are_off_in_the_live_presets_and_work_at_any_scale():
    for name in ("fast", "balanced"):
        p = preset(name)
        assert not p.pad_border and not p.edge_median
    q = preset("quality")
    assert q.pad_border and q.edge_median
    left, right = _textured_pair(shift=12, w=200, h=80)
    for scale, img in ((1.0, cv2.cvtColor(left, cv2.COLOR_GRAY2BGR)), (0.5, left)):
        d = Matcher(preset("quality", num_disparities=32, scale=scale)).compute(
            img, right if img.ndim == 2 else cv2.cvtColor(right, cv2.COLOR_GRAY2BGR)
        )
        assert d.shape == left.shape
        assert np.nanmedian(np.abs(d[5:-5, 14:-5] - 12)) < 0.5, scale
