"""PrintBoardButton: "Print board…": writes the board being edited as a PDF, PNG or SVG to print
at 100 % (with a 100 mm bar to check the scale)."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.errors import StereorigError


class PrintBoardButton(QtWidgets.QPushButton):
    """*board*: the BoardEditor; *banner*: where the file written (or the problem) is said."""

    def __init__(self, *, board, banner, parent=None):
        super().__init__("Print board…", parent)
        self.board, self.banner = board, banner
        self.clicked.connect(self._print_board)

    def _print_board(self):
        path, _ = QtWidgets.QFileDialog.getSaveFileName(
            self, "Print board", "board.pdf", "PDF (*.pdf);;PNG (*.png);;SVG (*.svg)"
        )
        if path:
            self.print_to(path)

    def print_to(self, path: str):
        from stereorig.core.calibrate.boards import render_board
        from stereorig.core.calibrate.boards.printing import fit_to_paper

        try:
            # a board too large for A4 is printed with the largest squares that fit, and the
            # editor takes the size printed, so that the session measures with the real squares
            spec, note = fit_to_paper(self.board.spec())
            render_board(spec, path)
            if note:
                self.board.set_spec(spec.to_spec())
                self.banner.show_message(
                    f"Written {path}: {note}; the board is now {spec.to_spec()}. Print at 100 % and "
                    "check the 100 mm bar.",
                    "warning",
                )
            else:
                self.banner.show_message(f"Written {path}: print at 100 % and check the 100 mm bar.", "info")
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
