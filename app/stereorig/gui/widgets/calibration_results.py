"""CalibrationResults: the Calibrate step's tabs, drawing one calibration outcome
(workflow.CalibrationOutcome): the per-pair error chart and residuals, the extrinsics in 3D, the
parameters, the rectification check, the depth resolution and the cross-validation. A pair's
images are read (those its corners were found in, after any swap) and rectified in a worker."""

from __future__ import annotations

from PySide6 import QtCore, QtWidgets

from stereorig.core.errors import StereorigError
from stereorig.core.rectification import rectification_check
from stereorig.gui.jobs import start_job
from stereorig.gui.widgets.crossval_plot import CrossValidationPlot
from stereorig.gui.widgets.depth_resolution_plot import DepthResolutionPlot
from stereorig.gui.widgets.error_chart import ErrorChart
from stereorig.gui.widgets.extrinsics_view import ExtrinsicsView
from stereorig.gui.widgets.image_pane import ImagePane
from stereorig.gui.widgets.parameter_table import ParameterTable
from stereorig.gui.widgets.residual_view import ResidualView

STEP_MS = 15  # between the drawing steps of a new outcome: the event loop paints and takes input


class CalibrationResults(QtWidgets.QTabWidget):
    """``show_outcome(outcome, residuals=None, first_view=None)`` draws a new outcome in small steps
    (each its own event, so the window never freezes) and emits *shown* at the end;
    ``judge(outcome)`` redraws only the cross-validation (the same solve judged again);
    ``clear()`` shows none."""

    shown = QtCore.Signal(object)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.outcome = None
        self._images: dict = {}  # pair index -> (left, right) images
        self._rect: dict = {}  # pair index -> rectification check image
        self._residuals = []
        self.chart = ErrorChart()
        self.chart.pairClicked.connect(self.show_pair)
        self.residuals = ResidualView()
        errors_tab = QtWidgets.QWidget()
        el = QtWidgets.QVBoxLayout(errors_tab)
        el.addWidget(self.chart, 2)
        el.addWidget(self.residuals, 3)
        # short names: eight tabs fit 764 px at 1366x768 ("Depth σ m…" was cut, "Compare" hidden);
        # the tooltip says each in full
        self.add_tab(errors_tab, "Errors", "per-pair reprojection errors and residuals")
        self.extrinsics = ExtrinsicsView()
        self.add_tab(self.extrinsics, "Extrinsics", "the cameras and the board poses in 3D")
        self.params = ParameterTable()
        params_tab = QtWidgets.QWidget()
        pl = QtWidgets.QVBoxLayout(params_tab)
        pl.setContentsMargins(0, 0, 0, 0)
        self.bow_label = QtWidgets.QLabel("")  # the board's bow, with advice when it is large
        self.bow_label.setWordWrap(True)
        self.bow_label.setMargin(4)
        pl.addWidget(self.bow_label)
        pl.addWidget(self.params, 1)
        self.add_tab(params_tab, "Parameters", "each parameter with its σ, and the board's bow")
        rect_tab = QtWidgets.QWidget()
        rl = QtWidgets.QVBoxLayout(rect_tab)
        self.rect_label = QtWidgets.QLabel("")
        self.rect_view = ImagePane("rectified pair")
        rl.addWidget(self.rect_label)
        rl.addWidget(self.rect_view, 1)
        self.add_tab(rect_tab, "Rectification", "a pair rectified: the rows should match")
        self.depth_plot = DepthResolutionPlot()
        self.add_tab(self.depth_plot, "Depth resolution", "how fine depth is over distance")
        self.crossval = CrossValidationPlot()
        self.add_tab(
            self.crossval, "Cross-check", "cross-validation: two halves of the pairs, calibrated apart"
        )

    def add_tab(self, widget, name: str, tip: str) -> int:
        """Add a tab of a short *name*, *tip* its tooltip."""
        i = self.addTab(widget, name)
        self.setTabToolTip(i, tip[0].upper() + tip[1:])
        return i

    def show_outcome(self, outcome, residuals=None, first_view=None):
        self.outcome = outcome
        res, c = outcome.result, outcome.calibration
        self._residuals = residuals if residuals is not None else res.residuals()
        self._images, self._rect = {}, {}
        self._store_view(first_view)
        self.chart.selected = set()
        steps = [
            lambda: self.chart.set_errors(c.pairs_used, c.per_view_errors, c.rms),
            lambda: self.residuals.show_all(self._residuals),
            lambda: self.show_pair(c.pairs_used[0]) if c.pairs_used else None,
            lambda: self.extrinsics.set_result(c, res.board_corners_3d(), res.rvecs, res.tvecs),
            lambda: self.params.set_calibration(c),
            lambda: self.bow_label.setText(bow_text(c)),
            lambda: self.depth_plot.set_rig(res.rectification.focal_px, res.rectification.baseline_mm),
            lambda: self.judge(outcome),
            lambda: self.shown.emit(outcome),
        ]
        self._run_steps(steps, outcome)

    def _run_steps(self, steps, outcome):
        # the same solve judged again meanwhile (another working distance) goes on drawing
        if not steps or self.outcome is None or self.outcome.result is not outcome.result:
            return
        steps[0]()
        QtCore.QTimer.singleShot(STEP_MS, self, lambda: self._run_steps(steps[1:], outcome))

    def judge(self, outcome):
        """The cross-validation of *outcome* (a new judgement of the outcome shown)."""
        if self.outcome is not None and outcome.result is self.outcome.result:
            self.outcome = outcome
        if outcome.cross_validation is not None:
            self.crossval.set_cross_validation(outcome.cross_validation)
        else:
            self.crossval.show_message(outcome.cross_validation_problem or "No cross-validation.")

    def clear(self):
        self.outcome, self._images, self._rect, self._residuals = None, {}, {}, []
        self.chart.selected = set()
        self.chart.set_errors((), [], float("nan"))
        self.residuals.clear()
        self.rect_view.clear_image()
        self.rect_label.setText("")
        self.extrinsics.clear_result()
        self.params.setRowCount(0)
        self.bow_label.setText("")
        self.depth_plot.clear()
        self.depth_plot.setTitle("")
        self.crossval.show_message("Calibrate to see the cross-validation.")

    # -- one pair ---------------------------------------------------------------------------
    def _store_view(self, view):
        if view is not None:
            index, images, rectified = view
            self._images[index], self._rect[index] = images, rectified

    def show_pair(self, index: int):
        """Residuals and the rectification check of a used pair (read in a worker the first
        time)."""
        o = self.outcome
        if o is None or index not in o.calibration.pairs_used:
            return
        if index not in self._images:

            def loaded(view):
                if self.outcome is not None and self.outcome.result is o.result:
                    self._store_view(view)
                    self._draw_pair(index)

            start_job(lambda: pair_view(o, index), done=loaded, owner=self)
            return
        self._draw_pair(index)

    def _draw_pair(self, index: int):
        res = self.outcome.result
        k = list(res.calibration.pairs_used).index(index)
        pair = res.used_pairs()[k]
        res_l, _ = self._residuals[k]
        imgs = self._images.get(index)
        if imgs is not None:
            self.residuals.show_pair(f"pair {index}, left", imgs[0], pair.left, res_l)
        self.rect_label.setText(
            f"Epipolar error over all used pairs: {res.epipolar_rms_px:.3f} px RMS, "
            f"{res.epipolar_max_px:.3f} px max; valid region {res.rectification.valid_roi}"
        )
        if self._rect.get(index) is not None:
            self.rect_view.set_title(f"pair {index} rectified (valid region in magenta)")
            self.rect_view.set_image(self._rect[index])


def bow_text(calib) -> str:
    """The board's bow as the Parameters tab shows it (with advice when it is large)."""
    from stereorig.core.calibrate.board_warp import advice

    if calib.board_warp_mm is None:
        return "Board: taken as flat (the bow was not solved)."
    std = (calib.std.get("board.kx_mm", float("nan")), calib.std.get("board.ky_mm", float("nan")))
    text = advice(calib.board_warp_mm, std).replace(" mm", "\u00a0mm")  # "0.3 / mm" not split
    return text[0].upper() + text[1:] + "."


def pair_view(outcome, index):
    """(index, (left, right) or None, rectification check or None) of a used pair, on the images
    its corners were found in (after a swap, the files called "right" hold the left camera's);
    for a worker. Images that cannot be read give None."""
    from stereorig.core.io.images import read_image

    if index is None:
        return None
    paths = outcome.reading.image_paths(index)
    if paths is None:
        return index, None, None
    try:
        imgs = read_image(paths[0]), read_image(paths[1])
    except StereorigError:
        return index, None, None
    return index, imgs, rectification_check(outcome.calibration, outcome.rectification, *imgs)
