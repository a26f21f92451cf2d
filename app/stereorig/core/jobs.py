"""Long jobs are generators: each ``yield`` is a :class:`Progress`, the return value is the
result. :func:`run_job` drives one with optional progress and cancel callbacks (the GUI wraps
the same generators in a worker and cancels between yields)."""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any, TypeVar

from stereorig.core.errors import Cancelled

R = TypeVar("R")


@dataclass(frozen=True)
class Progress:
    stage: str
    fraction: float  # 0..1 of the whole job
    message: str = ""
    value: float | None = None  # what the step is about, in the job's own unit (a distance, m)


Job = Generator[Progress, None, R]


def run_job(
    job: Generator[Progress, Any, R],
    on_progress: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
) -> R:
    """Run a job generator to its end and return its result; raise Cancelled when asked."""
    try:
        while True:
            p = next(job)
            if on_progress is not None:
                on_progress(p)
            if should_cancel is not None and should_cancel():
                job.close()
                raise Cancelled("cancelled by the user")
    except StopIteration as stop:
        return stop.value
