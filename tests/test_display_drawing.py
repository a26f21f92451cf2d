"""What the Depth step draws, made in the live loop's workers (core.depth.display, issue 27):
the images at their on-screen size and the 3D view's points within a budget. The depth maps and
the cloud themselves are not touched."""

import cv2
import numpy as np

from stereorig.core.colour import colourise
from stereorig.core.depth.display import DRAW_POINTS, budget_points, drawn_cloud, drawn_image, drawn_size
from stereorig.core.depth.pointcloud import PointCloud


def _scene(w=1280, h=720):
    from stereorig.core.acquire.synthetic import SyntheticRig

    rig = SyntheticRig(width=w, height=h)
    rig.open()
    try:
        return rig.read()
    finally:
        rig.close()


def test_the_drawn_cloud_is_its_own_points_within_the_budget():
    rng = np.random.default_rng(1)
    n = 73549  # a 1280x720 frame's cloud at decimation 2 (scripts/gui_bench.py)
    xyz = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-1, 1, n), rng.uniform(0.5, 5, n)])
    xyz = xyz.astype(np.float32)
    rgb = rng.integers(0, 256, (n, 3), dtype=np.uint8)
    pos, rgba = drawn_cloud(PointCloud(xyz, rgb))
    assert DRAW_POINTS // 2 < len(pos) <= DRAW_POINTS
    # the same points, unmoved: back from the y-up scene (x, z, -y) they are the cloud's every k-th
    k = budget_points(n, DRAW_POINTS).step
    back = np.column_stack([pos[:, 0], -pos[:, 2], pos[:, 1]])
    np.testing.assert_array_equal(back, xyz[::k])
    np.testing.assert_allclose(rgba[:, :3] * 255, rgb[::k], atol=1e-3)
    assert np.all(rgba[:, 3] == 1)
    assert pos.dtype == rgba.dtype == np.float32
    # spread over the whole cloud, not a part of it
    for a in range(3):
        lo, hi = np.percentile(xyz[:, a], [1, 99])
        dlo, dhi = np.percentile(back[:, a], [1, 99])
        assert abs(dlo - lo) < 0.02 * (hi - lo) and abs(dhi - hi) < 0.02 * (hi - lo)
    small = PointCloud(xyz[:500], None)  # under the budget: every point, white
    pos, rgba = drawn_cloud(small)
    assert len(pos) == 500 and np.all(rgba == 1)


def test_a_camera_image_drawn_smaller_is_the_image_downscaled():
    left = _scene(640, 360).left
    full_rgb = cv2.cvtColor(left, cv2.COLOR_BGR2RGB)
    for factor in (1.0, 1.47, 2.0, 2.9, 4.0):
        drawn = drawn_image(left, factor)
        size = drawn_size(left.shape, factor)
        assert drawn.shape == (size[1], size[0], 3)
        ref = cv2.resize(full_rgb, size, interpolation=cv2.INTER_AREA)
        # measured (640x360 synthetic scene): 0 at factors 1 and 2, 0.25-1.23 of 255 in the
        # mean at 1.47, 2.9 and 4 (halved by area, then linear)
        assert np.abs(drawn.astype(int) - ref).mean() < 2.0, factor
    assert drawn_image(left, 0.5).shape == full_rgb.shape  # never enlarged


def test_drawn_disparity_colours_are_the_maps_colours():
    rng = np.random.default_rng(2)
    disp = cv2.resize(rng.uniform(0, 128, (45, 80)).astype(np.float32), (1280, 720))
    disp[100:200, 300:500] = np.nan
    bgr = colourise(disp, 0, 128, "turbo")
    drawn = drawn_image(bgr, 3.1, nearest=True)
    assert drawn.shape == (232, 413, 3)

    def packed(rgb):
        return np.unique(rgb.reshape(-1, 3).astype(np.int32) @ np.array([65536, 256, 1]))

    own = packed(bgr[..., ::-1])
    assert np.isin(packed(drawn), own).all()  # no blended colour off the map


def test_the_live_cloud_is_made_on_a_grid_coarse_enough_for_the_3d_views_budget():
    """The 3D view draws ~20 000 points; at 1280x720 the live loop built 69k (decimation 2) and
    thinned them. With ``cloud_max_points`` the pipeline picks the grid step instead: the cloud
    is make_cloud's own at that step, within the budget, and the user's decimation stays the
    finest step (a small cloud is built as asked)."""
    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.depth.matching import preset
    from stereorig.core.depth.pipeline import DepthPipeline, PipelineOptions, cloud_step_for
    from stereorig.core.depth.pointcloud import make_cloud

    rig = SyntheticRig(width=640, height=360)
    rig.open()
    f = rig.read()
    calib = rig.true_calibration()
    full = DepthPipeline(calib, preset("fast"), PipelineOptions(cloud_step=1))
    r = full.process(f.left, f.right, cloud=True)
    assert len(r.cloud) > 60000  # every pixel's point
    cap = DepthPipeline(calib, preset("fast"), PipelineOptions(cloud_step=1, cloud_max_points=8000))
    c = cap.process(f.left, f.right, cloud=True).cloud
    step = cloud_step_for(r.disparity, full.geometry, 1, 8000)
    assert step >= 3
    assert 0.4 * 8000 < len(c) <= 8000
    ref = make_cloud(r.disparity, full.geometry, r.rect_left, 5.0, step=step)
    np.testing.assert_array_equal(c.xyz, ref.xyz)
    assert cloud_step_for(r.disparity, full.geometry, 2, 10**6) == 2  # within it: the decimation asked for
    assert cloud_step_for(r.disparity, full.geometry, 2, None) == 2


def test_the_loop_colours_with_the_range_chosen_and_names_it():
    """The loop colours each frame with the Depth step's range (the one the frame was matched
    over, its percentiles, or 0-64 px) and says which: the window draws those colours with
    that range on the bar and recolours nothing (recolouring a 1280x720 frame's on the GUI
    thread cost ~2 ms). With the range following the scene, the colours spanned the 96 px
    searched while the bar said 0-128."""
    from dataclasses import replace

    from stereorig.core.acquire.synthetic import SyntheticRig
    from stereorig.core.colour import FIXED_RANGE_PX, auto_range
    from stereorig.core.depth.display import shown_colours, shown_range
    from stereorig.core.depth.live import DepthJob
    from stereorig.core.depth.matching import preset
    from stereorig.core.depth.pipeline import PipelineOptions

    src = SyntheticRig(width=640, height=360, paced=False)
    frames = [src.read() for _ in range(8)]
    user = preset("fast", num_disparities=32, scale=0.5)  # fewer than the scene needs: it grows
    job = DepthJob(user, PipelineOptions(make_cloud=False))
    job.set_calibration(src.true_calibration())
    for f in frames[:6]:
        out = job.run(f)
    r = out.result
    assert r.search_range[1] > 32  # the range has followed the scene
    assert r.colour_mode == "matcher" and r.colour_range == tuple(float(v) for v in r.search_range)
    colours, drange = shown_colours(r, "matcher", "turbo", user)
    assert colours is r.colour and drange == r.colour_range  # drawn as made, labelled as made
    k = r.matched_step
    assert np.array_equal(colourise(r.disparity[::k, ::k], *r.search_range, "turbo"), r.colour)
    for mode, expect in (("fixed", FIXED_RANGE_PX), ("auto", None)):
        job.set_options(colour_range_mode=mode, colour_map="grey")
        r2 = job.run(frames[6]).result
        expect = expect or auto_range(r2.disparity)
        assert (r2.colour_mode, r2.colour_map) == (mode, "grey") and r2.colour_range == expect
        assert shown_colours(r2, mode, "grey", user)[0] is r2.colour
    # a frame coloured before the choice changed is recoloured for the new one, with its range
    colours, drange = shown_colours(r2, "matcher", "turbo", user)
    assert colours is not r2.colour and drange == shown_range(r2, "matcher", "turbo", user)
    assert drange == tuple(float(v) for v in r2.search_range)
    assert np.array_equal(colours, colourise(r2.disparity[::k, ::k], *drange, "turbo"))
    # the matcher's range without a search range (a result made elsewhere): the settings'
    assert shown_range(replace(r2, search_range=None), "matcher", "turbo", user) == (0.0, 32.0)
