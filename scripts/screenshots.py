"""Save a screenshot of every page to docs/screenshots (run under Xvfb:
xvfb-run -a .venv/bin/python scripts/screenshots.py)."""

import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("STEREORIG_CONFIG_DIR", tempfile.mkdtemp())

from stereorig.gui.app import make_app, pump  # noqa: E402
from stereorig.gui.screenshots import save_page_screenshots, save_workflow_screenshots  # noqa: E402
from stereorig.gui.window import MainWindow  # noqa: E402


def main(out: str) -> int:
    make_app()
    w = MainWindow(settings={}, warnings=[])
    w.resize(1366, 768)  # a laptop screen: what most technicians have
    w.show()

    pump(2000)
    for p in save_page_screenshots(w, out, pump):
        print(p)
    for p in save_workflow_screenshots(w, out, pump, tempfile.mkdtemp()):
        print(p)
    w.close()
    return 0


if __name__ == "__main__":
    sys.exit(
        main(sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).parent.parent / "docs" / "screenshots"))
    )
