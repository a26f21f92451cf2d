"""SessionBox: the Capture step's "Session folder" box: the folder of the rig's session (Enter
switches to the session in the folder typed), New session, Choose…, Import pairs… (from two
folders, or one holding both cameras' images), and how many pairs the session holds."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from PySide6 import QtCore, QtWidgets

from stereorig.core.errors import StereorigError
from stereorig.gui.jobs import start_job


def _image_size(path) -> tuple[int, int] | None:
    """An image's width and height from its header (None when it cannot be read: the import
    says why for that pair)."""
    from PIL import Image

    try:
        with Image.open(path) as im:
            return im.size
    except Exception:  # noqa: BLE001 - any unreadable file: the import itself reports it
        return None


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
        # one folder holding both cameras first (the common layout); two folders second
        self.import_menu = QtWidgets.QMenu(imp)
        self.import_menu.addAction("From one folder (both cameras)…", self.import_one_folder_dialog)
        self.import_menu.addAction("From two folders (left, then right)…", self.import_two_folders_dialog)
        imp.setMenu(self.import_menu)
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
        self._action = None  # what the banner's button does (set with the message it belongs to)
        banner.actionClicked.connect(self._banner_action)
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

    def import_pairs(self, left_dir, right_dir=None, done=None, *, into_new_session: bool = False):
        """Import pairs from two folders (or globs), or from one folder holding both cameras'
        images (*right_dir* None): the pairing rule found is shown, the progress too. Pairs of
        another image size than the session's are not mixed in: the banner offers a new session
        for them (*into_new_session* takes it at once)."""
        from stereorig.core.io.images import image_pairs, pair_folder

        try:
            if right_dir in (None, ""):
                found = pair_folder(left_dir)
                pairs, rule = found.pairs, found.describe()
            else:
                pairs, rule = image_pairs(left_dir, right_dir), ""
            if into_new_session:
                self.new_session()
            s = self.ensure_session()
        except StereorigError as e:
            self.banner.show_message(str(e), "error")
            return None
        size = _image_size(pairs[0][0]) if pairs else None
        if s.pairs and s.image_size and size and tuple(size) != tuple(s.image_size):
            # one session holds one image size: it said "imported 0 of 25 pairs; skipped: image
            # size 640x512 differs…" after reading them all, and offered nothing
            n = len(s.pairs)
            self._action = lambda: self.import_pairs(left_dir, right_dir, done, into_new_session=True)
            self.banner.show_message(
                f"these {len(pairs)} pairs are {size[0]}x{size[1]}; the session's {n} pair"
                f"{'' if n == 1 else 's'} are {s.image_size[0]}x{s.image_size[1]}, and one session "
                "holds one image size (one rig)",
                "warning",
                action="Import into a new session",
            )
            return None
        self._action = None
        where = Path(left_dir).name or str(left_dir)
        self.banner.show_message(f"importing {len(pairs)} pairs from {where}…", "info")
        rig = self.rig

        def job():
            return (yield from rig.import_pairs(pairs))

        def progress(p):
            k = min(len(pairs), int(round(p.fraction * len(pairs))) + 1)
            self.banner.show_message(f"importing pair {k} of {len(pairs)} from {where}…", "info")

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
            job,
            done=finished,
            progress=progress,
            failed=lambda m: self.banner.show_message(m, "error"),
            owner=self,
        )

    def _banner_action(self):
        action, self._action = self._action, None
        if action is not None:
            action()

    def _folder_dialog(self, title: str, accept: str) -> str:
        """A folder dialog that says in its own body which folder it wants (the title alone is
        invisible without a window manager, and the two dialogs looked the same)."""
        dlg = QtWidgets.QFileDialog(self, title, self.folder.text())
        dlg.setFileMode(QtWidgets.QFileDialog.Directory)
        dlg.setOption(QtWidgets.QFileDialog.ShowDirsOnly, True)
        dlg.setOption(QtWidgets.QFileDialog.DontUseNativeDialog, True)
        dlg.setLabelText(QtWidgets.QFileDialog.LookIn, title)
        dlg.setLabelText(QtWidgets.QFileDialog.Accept, accept)
        if dlg.exec() != QtWidgets.QDialog.Accepted or not dlg.selectedFiles():
            return ""
        return dlg.selectedFiles()[0]

    def import_one_folder_dialog(self):
        a = self._folder_dialog("The folder holding BOTH cameras' images", "Import both cameras")
        if a:
            self.import_pairs(a)

    def import_two_folders_dialog(self):
        a = self._folder_dialog("Step 1 of 2: the LEFT camera's folder", "Use as LEFT")
        if not a:
            return
        b = self._folder_dialog("Step 2 of 2: the RIGHT camera's folder", "Use as RIGHT")
        if b:
            self.import_pairs(a, b)
