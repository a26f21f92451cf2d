"""GUI benchmark (not a test): frames the Depth step shows per second on the synthetic rig, with
and without the 3D view. Run under Xvfb:
    xvfb-run -a .venv/bin/python scripts/gui_bench.py [--size 640x360] [--seconds 10]"""

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("STEREORIG_CONFIG_DIR", tempfile.mkdtemp())


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--preset", default="fast")
    args = ap.parse_args()
    w_, h_ = (int(v) for v in args.size.split("x"))

    from stereorig.core.matching import preset
    from stereorig.core.synthetic import SyntheticRig
    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    app = make_app()
    win = MainWindow(settings={}, warnings=[], autostart=False)
    win.resize(1400, 860)
    win.show()

    def pump(s):
        end = time.monotonic() + s
        while time.monotonic() < end:
            app.processEvents()
            time.sleep(0.002)

    rig = SyntheticRig(width=w_, height=h_, fps=30, paced=True)
    win.controller.set_source(rig, {})
    page = win.page("depth")
    page.matcher.set_params(preset(args.preset, num_disparities=64), emit=True)
    win.steps.setCurrentRow(4)
    out = {"size": args.size, "preset": args.preset, "source_fps": 30}
    for with_3d in (True, False):
        page.show_cloud.setChecked(with_3d)
        pump(2.0)
        shown, seen = 0, set()
        t0 = time.monotonic()
        while time.monotonic() - t0 < args.seconds:
            app.processEvents()
            if page.last is not None and id(page.last) not in seen:
                seen.add(id(page.last))
                shown += 1
            time.sleep(0.002)
        key = "with_3d" if with_3d else "without_3d"
        out[f"shown_fps_{key}"] = shown / args.seconds
        out[f"processing_fps_{key}"] = win.controller.processing_fps()
        out[f"stages_ms_{key}"] = {k: round(v, 1) for k, v in page.last.result.stages_ms.items()}
    win.close()
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
