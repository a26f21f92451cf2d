"""DepthSigmaMapView: where the calibration is weak — the depth σ the covariance predicts over
the view at the working distance (core/calibrate/depth_sigma_map.py), with the advice on where to
add pairs. The map and its image are computed in a worker (``prepare``); this only draws them."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.gui.jobs import start_job
from stereorig.gui.widgets.image_pane import ImagePane


def prepare(outcome, width: int = 640):
    """The (map, image) of an outcome at its working distance: for a worker, not the GUI thread."""
    from stereorig.core.calibrate.depth_sigma_map import outcome_sigma_map, sigma_map_image

    smap = outcome_sigma_map(outcome)
    return smap, sigma_map_image(smap, width)


class DepthSigmaMapView(QtWidgets.QWidget):
    """``show_outcome(outcome)`` computes an outcome's map in a worker and draws it;
    ``set_map(smap, image)`` draws a prepared one; ``show_message(text)`` shows none."""

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(4, 4, 4, 4)
        self.summary = QtWidgets.QLabel("")
        self.summary.setWordWrap(True)
        lay.addWidget(self.summary)
        self.pane = ImagePane("")  # the summary above is its title: nothing over the first row
        self.pane.label.setVisible(False)
        lay.addWidget(self.pane, 1)
        self.legend = QtWidgets.QLabel(
            "Each cell: the σ of the depth of a point seen there, from the calibration's covariance "
            "(dark: certain, yellow: least certain, the scale ending at 10 times the median; grey: not seen "
            "by both cameras)."
        )
        self.legend.setWordWrap(True)
        self.legend.setStyleSheet("color: #666")
        lay.addWidget(self.legend)
        self.map = None
        self.worker = None
        self._key = None  # (the solve, the working distance) of the map shown or coming
        self.show_message("The depth σ map is drawn after a calibration.")

    def show_outcome(self, outcome):
        """Compute and draw *outcome*'s map (None: show none); the same solve at the same
        working distance is not computed again. Returns the worker, or None."""
        if outcome is None:
            self._key = None
            self.show_message("The depth σ map is drawn after a calibration.")
            return None
        key = (id(outcome.result), outcome.working_distance_m)
        if key == self._key:
            return None
        self._key = key
        self.show_message("Depth σ map: computing the covariance…")

        def done(out):
            if self._key == key:
                self.set_map(*out)

        def failed(msg):
            if self._key == key:
                self.show_message(f"Depth σ map: {msg}")

        def finished():
            if self.worker is worker:
                self.worker = None

        worker = start_job(lambda: prepare(outcome), owner=self, done=done, failed=failed, finished=finished)
        self.worker = worker
        return worker

    def show_message(self, text: str):
        self.map = None
        self.pane.clear_image()
        self.summary.setText(text)

    def set_map(self, smap, image):
        self.map = smap
        self.pane.set_image(image)
        advice = smap.advice()
        head, _, rest = smap.describe().partition(": ")
        self.summary.setText(
            f"<b>{head[0].upper() + head[1:]}</b>: {rest}."
            + (f"<br><span style='color:#b06000'>{advice[0].upper() + advice[1:]}.</span>" if advice else "")
        )
