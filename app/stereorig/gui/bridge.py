"""RigBridge: delivers the core rig's signals on the GUI thread. The rig emits in whatever
thread made the change (a worker's result, a shot kept in the background); widgets must only be
touched on the GUI thread, so every connection made through the bridge is called there."""

from __future__ import annotations

import functools
import itertools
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
        self._slots: dict[str, list[tuple[Callable, int]]] = {}
        self._tokens = itertools.count()
        # a queued connection when emitted from another thread (this object lives in the GUI's)
        self._relay.connect(self._dispatch)
        self._forwarders = {name: self._forwarder(name) for name in rig.events.signals}
        for name, fwd in self._forwarders.items():
            getattr(rig.events, name).connect(fwd, check_nargs=False)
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
        token = next(self._tokens)  # the owner is not captured: no reference to a dying widget
        self._slots.setdefault(signal, []).append((slot, token))
        if owner is not None:
            owner.destroyed.connect(functools.partial(self._forget, token))

    def _forget(self, token, *_):
        for name, entries in self._slots.items():
            self._slots[name] = [e for e in entries if e[1] != token]

    def _dispatch(self, name: str, args: tuple):
        for slot, _token in list(self._slots.get(name, ())):
            slot(*args)

    def stop(self):
        """The window is closing: nothing is forwarded any more (a job finishing later in a
        worker thread must not reach widgets that are being deleted)."""
        self._poll.stop()
        for name, fwd in self._forwarders.items():
            getattr(self.rig.events, name).disconnect(fwd, missing_ok=True)
        self._forwarders = {}
