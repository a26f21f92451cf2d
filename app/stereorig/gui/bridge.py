"""RigBridge: delivers the core rig's signals on the GUI thread. The rig emits in whatever
thread made the change (a worker's result, a shot kept in the background); widgets must only be
touched on the GUI thread, so every connection made through the bridge is called there."""

from __future__ import annotations

from collections.abc import Callable

from PySide6 import QtCore

from stereorig.core.rig import Rig


class RigBridge(QtCore.QObject):
    """``bridge.connect("calibrationChanged", slot, owner=widget)`` calls *slot* on the GUI
    thread whenever the rig emits that signal, until *owner* is destroyed. It also polls the
    source's health on a timer (``Rig.poll``)."""

    _relay = QtCore.Signal(str, tuple)
    POLL_MS = 100

    def __init__(self, rig: Rig, parent=None):
        super().__init__(parent)
        self.rig = rig
        self._slots: dict[str, list[tuple[Callable, QtCore.QObject | None]]] = {}
        # a queued connection when emitted from another thread (this object lives in the GUI's)
        self._relay.connect(self._dispatch)
        for name in rig.events.signals:
            getattr(rig.events, name).connect(self._forwarder(name), check_nargs=False)
        self._poll = QtCore.QTimer(self, interval=self.POLL_MS)
        self._poll.timeout.connect(rig.poll)
        self._poll.start()

    def _forwarder(self, name: str):
        def forward(*args):
            self._relay.emit(name, args)

        return forward

    def connect(self, signal: str, slot: Callable, owner: QtCore.QObject | None = None):
        if not hasattr(self.rig.events, signal):
            raise AttributeError(f"the rig has no signal '{signal}'")
        entry = (slot, owner)
        self._slots.setdefault(signal, []).append(entry)
        if owner is not None:
            owner.destroyed.connect(lambda *_: self._forget(owner))

    def _forget(self, owner):
        for name, entries in self._slots.items():
            self._slots[name] = [e for e in entries if e[1] is not owner]

    def _dispatch(self, name: str, args: tuple):
        for slot, _owner in list(self._slots.get(name, ())):
            slot(*args)

    def stop(self):
        self._poll.stop()
