"""Run by test_laptop_screen.py on its own Xvfb screen: opens the window with no saved settings,
shows each step and prints, as JSON, the screen's available area, the window's frame and the
minimum sizes of the window and of the page."""

import json
import sys

from PySide6 import QtWidgets

from stereorig.gui.app import make_app, pump
from stereorig.gui.window import MainWindow


def main() -> int:
    make_app()
    w = MainWindow(settings={}, warnings=[])
    w.show()

    pump(1000)
    scr = w.screen().availableGeometry()
    out = {"screen": [scr.width(), scr.height()], "steps": []}
    for i in range(w.steps.count()):
        w.steps.setCurrentRow(i)
        pump(500)
        fg, ms, pm = w.frameGeometry(), w.minimumSizeHint(), w.current_page().minimumSizeHint()
        # a scrolling panel whose contents are wider than its view (a horizontal scroll bar, or
        # controls cut at the right edge)
        wide = [
            [type(a.widget()).__name__, a.widget().minimumSizeHint().width(), a.viewport().width()]
            for a in w.current_page().findChildren(QtWidgets.QScrollArea)
            if a.isVisible()
            and a.widget() is not None
            and a.widgetResizable()
            and a.widget().minimumSizeHint().width() > a.viewport().width() + 1
        ]
        out["steps"].append(
            {
                "step": w.current_page().title,
                "frame": [fg.x(), fg.y(), fg.width(), fg.height()],
                "window_min": [ms.width(), ms.height()],
                "page_min": [pm.width(), pm.height()],
                "too_wide": wide,
            }
        )
    w.close()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
