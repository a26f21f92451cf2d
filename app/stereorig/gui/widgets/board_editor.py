"""BoardEditor: checkerboard or ChArUco with its dimensions; builds a BoardSpec. Its *Detect…*
button finds a checkerboard's inner-corner count from a folder of image pairs
(boards.autosize.find_board_size, in a worker thread); the square size stays the user's."""

from __future__ import annotations

import functools

from PySide6 import QtCore, QtWidgets

from stereorig.core.calibrate.boards import ARUCO_DICTS, BoardSpec, parse_board_spec
from stereorig.core.errors import BoardError, StereorigError


class BoardEditor(QtWidgets.QGroupBox):
    changed = QtCore.Signal()

    def __init__(self, parent=None):
        super().__init__("Board", parent)
        form = QtWidgets.QFormLayout(self)
        self.kind = QtWidgets.QComboBox()
        self.kind.addItems(["checkerboard", "charuco"])
        self.cols = QtWidgets.QSpinBox(minimum=2, maximum=40, value=9)
        self.rows = QtWidgets.QSpinBox(minimum=2, maximum=40, value=6)
        self.square = QtWidgets.QDoubleSpinBox(minimum=1, maximum=500, value=25, decimals=2, suffix=" mm")
        self.marker = QtWidgets.QDoubleSpinBox(minimum=1, maximum=500, value=18, decimals=2, suffix=" mm")
        self.dictionary = QtWidgets.QComboBox()
        self.dictionary.addItems(sorted(ARUCO_DICTS))
        self.dictionary.setCurrentText("DICT_5X5_100")
        self.counts_label = QtWidgets.QLabel("Inner corners")
        form.addRow("Type", self.kind)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.cols)
        row.addWidget(QtWidgets.QLabel("x"))
        row.addWidget(self.rows)
        self.detect = QtWidgets.QPushButton("Detect…")
        self.detect.setToolTip(
            "Find the checkerboard's inner-corner count from a folder of image pairs "
            "(left/ + right/, or left01/right01 ...). The square size cannot be seen: enter it."
        )
        self.detect.clicked.connect(self._choose_folder)
        row.addWidget(self.detect)
        form.addRow(self.counts_label, row)
        form.addRow("Square", self.square)
        form.addRow("Marker", self.marker)
        form.addRow("Dictionary", self.dictionary)
        self.error = QtWidgets.QLabel("")
        self.error.setStyleSheet("color:#c5221f;")
        self.error.setWordWrap(True)
        form.addRow(self.error)
        self.found = QtWidgets.QLabel("")  # what Detect found
        self.found.setWordWrap(True)
        form.addRow(self.found)
        self._worker = None
        for w in (self.cols, self.rows, self.square, self.marker):
            w.valueChanged.connect(self._changed)
        self.kind.currentIndexChanged.connect(self._changed)
        self.dictionary.currentIndexChanged.connect(self._changed)
        self._changed()

    def _changed(self, *_):
        charuco = self.kind.currentText() == "charuco"
        self.counts_label.setText("Squares" if charuco else "Inner corners")
        self.marker.setEnabled(charuco)
        self.dictionary.setEnabled(charuco)
        self.detect.setEnabled(not charuco and getattr(self, "_worker", None) is None)
        try:
            self.spec()
            self.error.setText("")
        except BoardError as e:
            self.error.setText(str(e))
        self.changed.emit()

    def spec(self) -> BoardSpec:
        if self.kind.currentText() == "charuco":
            return BoardSpec(
                "charuco",
                self.cols.value(),
                self.rows.value(),
                self.square.value(),
                self.marker.value(),
                self.dictionary.currentText(),
            )
        return BoardSpec("checkerboard", self.cols.value(), self.rows.value(), self.square.value())

    def set_spec(self, spec: BoardSpec | str):
        if isinstance(spec, str):
            spec = parse_board_spec(spec)
        self.kind.setCurrentText(spec.kind)
        self.cols.setValue(spec.cols)
        self.rows.setValue(spec.rows)
        self.square.setValue(spec.square_mm)
        if spec.kind == "charuco":
            self.marker.setValue(spec.marker_mm)
            self.dictionary.setCurrentText(spec.dictionary)

    # -- Detect: the inner-corner count from the images -----------------------------------------
    def _choose_folder(self):
        folder = QtWidgets.QFileDialog.getExistingDirectory(self, "Folder of board image pairs")
        if folder:
            self.detect_from_folder(folder)

    def detect_from_folder(self, folder, done=None):
        """Pair the folder's images (core.io.images.pair_folder) and detect_size on them."""
        from stereorig.core.io.images import pair_folder

        try:
            pairs = pair_folder(folder).pairs
        except StereorigError as e:
            self.found.setText(str(e))
            return None
        return self.detect_size(pairs, done)

    def detect_size(self, pairs, done=None):
        """Find the board's size from *pairs* ((left, right) paths or images) in a worker; on
        success the counts are set (the type becomes checkerboard) and the label says what was
        found; *done* gets the SizeFound (or None when nothing was found)."""
        from stereorig.core.calibrate.boards.autosize import AutoBoard, find_board_size
        from stereorig.gui.jobs import start_job

        if self._worker is not None:
            return self._worker
        self.found.setText(f"looking for the board in {len(pairs)} pairs…")
        self.detect.setEnabled(False)

        def ok(size):
            self.kind.setCurrentText("checkerboard")
            self.cols.setValue(size.cols)
            self.rows.setValue(size.rows)
            self.found.setText(
                f"found a {size.cols}x{size.rows} board (inner corners) in {size.pairs_found} of "
                f"{size.pairs} pairs; enter its square size"
            )
            if done is not None:
                done(size)

        def failed(msg):
            self.found.setText(msg)
            if done is not None:
                done(None)

        def finished():
            self._worker = None
            self._changed()

        self._worker = start_job(
            functools.partial(find_board_size, list(pairs), AutoBoard(self.square.value())),
            done=ok,
            failed=failed,
            finished=finished,
            owner=self,
        )
        return self._worker
