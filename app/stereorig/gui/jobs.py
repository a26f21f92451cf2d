"""Run any core job in a worker thread, with progress and cancel: the one helper every page
uses. A job is a generator (each ``yield`` a Progress, its return value the result) or a plain
callable; callbacks arrive on the GUI thread (superqt's thread_worker)."""

from __future__ import annotations

from collections.abc import Callable

import shiboken6
from superqt.utils import create_worker

from stereorig.core.errors import StereorigError

_running: list = []  # workers are kept alive until they finish


def start_job(
    job: Callable,
    *,
    done: Callable | None = None,
    failed: Callable[[str], None] | None = None,
    progress: Callable | None = None,
    cancelled: Callable[[], None] | None = None,
    finished: Callable[[], None] | None = None,
    exception: Callable[[BaseException], None] | None = None,
    owner=None,
):
    """Start *job* (a callable; a generator function reports progress and can be cancelled
    between yields with ``worker.quit()``). A StereorigError reaches *failed* as its sentence;
    any other error as "unexpected error: ..."; *exception*, if given, gets the exception itself
    after that. With *owner* (a widget), no callback runs once it has been deleted (a job that
    ends after its window closed). Returns the worker."""
    # errors go to *failed*/*exception* when given (superqt would also re-raise them in the loop)
    handled = failed is not None or exception is not None
    worker = create_worker(job, _start_thread=False, _ignore_errors=handled)
    live = (lambda: shiboken6.isValid(owner)) if owner is not None else (lambda: True)

    def guarded(fn):
        return None if fn is None else (lambda *a: fn(*a) if live() else None)

    done, failed, progress = guarded(done), guarded(failed), guarded(progress)
    cancelled, finished, exception = guarded(cancelled), guarded(finished), guarded(exception)
    if done is not None:
        worker.returned.connect(done)
    if progress is not None and hasattr(worker, "yielded"):
        worker.yielded.connect(progress)
    if cancelled is not None and hasattr(worker, "aborted"):
        worker.aborted.connect(cancelled)

    def on_error(exc):
        if failed is not None:
            failed(str(exc) if isinstance(exc, StereorigError) else f"unexpected error: {exc}")
        if exception is not None:
            exception(exc)

    worker.errored.connect(on_error)
    if finished is not None:
        worker.finished.connect(finished)
    worker.finished.connect(lambda: _running.remove(worker) if worker in _running else None)
    _running.append(worker)
    worker.start()
    return worker
