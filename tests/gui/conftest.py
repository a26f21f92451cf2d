import os

import pytest

if not os.environ.get("DISPLAY") and os.environ.get("QT_QPA_PLATFORM") not in ("offscreen", "minimal"):
    if os.environ.get("CI"):
        raise RuntimeError("GUI tests need a display: run them through scripts/test.sh (Xvfb)")
    pytest.skip("no display: run the GUI tests through scripts/test.sh (Xvfb)", allow_module_level=True)


from stereorig.gui.app import share_gl_contexts  # noqa: E402

share_gl_contexts()  # before pytest-qt creates the QApplication


@pytest.fixture(autouse=True)
def isolated_settings(tmp_path, monkeypatch):
    d = tmp_path / "config"
    monkeypatch.setenv("STEREORIG_CONFIG_DIR", str(d))
    return d


@pytest.fixture
def window(qtbot):
    import threading

    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    make_app()
    before = {t.ident for t in threading.enumerate()}
    w = MainWindow(settings={}, warnings=[])
    qtbot.addWidget(w)
    w.show()
    qtbot.waitUntil(lambda: w.rig.latest() is not None, timeout=10000)
    yield w
    w.close()
    leftover = [t for t in threading.enumerate() if t.ident not in before and t.name.startswith("stereorig")]
    # closing asks every thread to stop and waits 2 s; a worker inside one slow frame (a core kept
    # busy by another program) may end a little later: a leak is a thread that does not end at all
    for t in leftover:
        t.join(15.0)
    assert not [t for t in leftover if t.is_alive()], leftover


@pytest.fixture
def stepped_window(qtbot):
    """The window on a rig in stepping mode: no capture or processing threads; ``pull(window)``
    reads a frame, runs the current page's consumers on it and draws the result, exactly."""
    from stereorig.core.rig import Rig
    from stereorig.gui.app import make_app
    from stereorig.gui.window import MainWindow

    make_app()
    w = MainWindow(settings={}, warnings=[], autostart=False, rig=Rig(sync=True))
    qtbot.addWidget(w)
    w.show()
    w.page("rig").apply()  # the synthetic rig, as at start-up
    yield w
    w.close()


def pull(window, n: int = 1):
    """Step the rig *n* frames and draw what the current page has (GUI thread, no waiting)."""
    assert window.rig.step(n) == n, window.rig.error
    window.current_page().refresh_view()
