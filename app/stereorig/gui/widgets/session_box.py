"""SessionBox: the Capture step's "Session folder" box: the folder of the rig's session (Enter
switches to the session in the folder typed), New session, Choose…, Import pairs… (from two
folders, or one holding both cameras' images), and how many pairs the session holds."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from PySide6 import QtCore, QtWidgets

from stereorig.core.errors import StereorigError
from stereorig.gui.jobs import start_job


def default_session_folder() -> Path:
    return Path.home() / "stereorig-sessions" / dt.datetime.now().strftime("%Y%m%d-%H%M%S")


class SessionBox(QtWidgets.QGroupBox):
    """*board*: the BoardEditor whose board a new session takes; *banner*: where problems and
    imports are said. ``imported`` follows a finished import (its results)."""

    imported = QtCore.Signal(object)

    def __init__(self, *, rig, bridge, board, banner, parent=None):
        super().__init__("Session folder", parent)
        self.rig, self.board, self.banner = rig, board, banner
        sl = QtWidgets.QVBoxLayout(self)
        self.folder = QtWidgets.QLineEdit(str(default_session_folder()))
        self.folder.setToolTip("Press Enter (or leave the field) to switch to the session in this folder")
        self.folder.editingFinished.connect(lambda: self.choose_folder(self.folder.text()))
        row = QtWidgets.QHBoxLayout()
        choose = QtWidgets.QPushButton("Choose…")
        choose.clicked.connect(self._choose_folder_dialog)
        imp = QtWidgets.QPushButton("Import pairs…")
        imp.clicked.connect(self._import_dialog)
        new = QtWidgets.QPushButton("New session")
        new.setToolTip("Start an empty session in a new dated folder")
        new.clicked.connect(self.new_session)
        row.addWidget(new)
        row.addWidget(choose)
        row.addWidget(imp)
        sl.addWidget(self.folder)
        sl.addLayout(row)
        self.session_label = QtWidgets.QLabel("no pairs yet")
        self.session_label.setWordWrap(True)
        sl.addWidget(self.session_label)
        bridge.connect("sessionChanged", self._show_session, owner=self)
        bridge.connect("pairsChanged", lambda s: self._show_count(), owner=self)
        self._show_session(rig.session)

    def _show_session(self, s):
        if s is None:
            return
        self.folder.blockSignals(True)
        self.folder.setText(str(s.folder))
        self.folder.blockSignals(False)
        self._show_count()

    def _show_count(self):
        s = self.rig.session
        if s is None:
            return
        # the folder's name (its full path in the tooltip and the field above): a long path
        # has no space to wrap at and would widen the panel
        n = len(s.pairs)
        self.session_label.setText(f"{n} pair{'' if n == 1 else 's'} in {s.folder.name}")
        self.session_label.setToolTip(str(s.folder))

    def ensure_session(self):
        """The rig's session for the folder and board shown (switching to it if need be)."""
        return self.rig.use_session_folder(self.folder.text(), self.board.spec())

    def ensure(self) -> bool:
        """ensure_session, a problem said in the banner: False then."""
        try:
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return False
        return True

    def choose_folder(self, folder: str) -> bool:
        """Switch to the session in *folder* at once: its pairs if it holds one, else a new,
        empty session (written when its first pair is kept)."""
        folder = folder.strip()
        if not folder:
            return False
        s = self.rig.session
        if s is not None and str(s.folder) == folder:
            return True
        try:
            board = self.board.spec()
        except StereorigError:
            board = s.board if s is not None else None
        try:
            if board is None:
                self.rig.open_session(folder)
            else:
                self.rig.use_session_folder(folder, board)
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return False
        return True

    def new_session(self) -> bool:
        """An empty session in a new dated folder (written when its first pair is kept)."""
        return self.choose_folder(str(default_session_folder()))

    def _choose_folder_dialog(self):
        d = QtWidgets.QFileDialog.getExistingDirectory(self, "Session folder", self.folder.text())
        if d:
            self.choose_folder(d)

    def import_pairs(self, left_dir, right_dir=None, done=None):
        """Import pairs from two folders (or globs), or from one folder holding both cameras'
        images (*right_dir* None): the pairing rule found is shown."""
        from stereorig.core.io.images import image_pairs, pair_folder

        try:
            if right_dir in (None, ""):
                found = pair_folder(left_dir)
                pairs, rule = found.pairs, found.describe()
            else:
                pairs, rule = image_pairs(left_dir, right_dir), ""
            self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None

        rig = self.rig

        def job():
            return (yield from rig.import_pairs(pairs))

        def finished(results):
            bad = [(Path(p).name, r.reason) for p, r in results if not r.accepted]
            self.imported.emit(results)
            kept = len(results) - len(bad)
            msg = f"imported {kept} of {len(results)} pairs" + (f" ({rule})" if rule else "")
            # one line per reason, with how many pairs it stopped (one reason was repeated 4 times)
            reasons: dict[str, list[str]] = {}
            for name, why in bad:
                reasons.setdefault(why, []).append(name)
            said = "; ".join(
                f"{why} ({len(names)} pair{'' if len(names) == 1 else 's'}, e.g. {names[0]})"
                for why, names in reasons.items()
            )
            kind = "error" if kept == 0 and results else "warning" if bad else "info"
            self.banner.show_message(msg + (f"; skipped: {said}" if bad else ""), kind)
            if done:
                done(results)

        return start_job(
            job, done=finished, failed=lambda m: self.banner.show_message(m, "error"), owner=self
        )

    def _import_dialog(self):
        from stereorig.core.io.images import pair_folder

        a = QtWidgets.QFileDialog.getExistingDirectory(
            self, "Folder of the pairs (both cameras), or of the LEFT images"
        )
        if not a:
            return
        try:
            pair_folder(a)  # one folder holding both: no second question
            self.import_pairs(a)
            return
        except StereorigError:
            pass
        b = QtWidgets.QFileDialog.getExistingDirectory(self, "Folder of the RIGHT images")
        if b:
            self.import_pairs(a, b)
