"""The rig model: one Qt-free object that owns the workflow's state.

A script, the command line, the benchmarks and the window all drive the same :class:`Rig`:
the frame source and its reader thread, the live loop (consumers with one-slot inboxes), the
current calibration and the file it came from, the current capture session with its excluded
pairs, the matcher parameters, the synthetic rig's misalignment and the range-check table.
Every change is announced on ``rig.events`` (psygnal signals, no Qt):

=====================  ==========================  =============================================
signal                 argument                    emitted when
=====================  ==========================  =============================================
``sourceChanged``      source name (str)           a source was started (or "" when stopped)
``sourceFailed``       message (str)               the source reported an error or stalled
``sourceRecovered``    –                           frames flow again after a stall
``calibrationChanged`` StereoCalibration or None   a calibration was solved, loaded or cleared
``outcomeChanged``     CalibrationOutcome or None  a calibration run's outcome became current, was
                                                   re-judged, or no longer belongs (another session,
                                                   a calibration loaded from a file)
``sessionChanged``     Session or None             another session was opened or started
``pairsChanged``       Session                     pairs were kept, deleted, imported or excluded
``matcherChanged``     MatcherParams               the matcher parameters changed
``syntheticChanged``   misalignment (dict)         the synthetic rig's misalignment changed
``rangeRowsChanged``   rows (tuple of RangeRow)    range-check rows were added, replaced, deleted
``workingDistanceChanged`` metres (float)          the distance the rig will measure at changed
``accuracyTargetChanged``  percent (float)         the depth accuracy the capture aims at changed
``healthRecorded``     history (list of dict)      a health check was stored beside the calibration
``resultReady``        consumer key (str)          a consumer published a result (worker thread)
=====================  ==========================  =============================================

Signals are emitted in the thread that made the change; ``resultReady`` and the ``pairsChanged``
of a shot come from worker threads. The GUI delivers them on its own thread (one adapter).

``Rig(sync=True)`` runs no threads: :meth:`Rig.step` reads one frame and runs every consumer
on it in the caller's thread, so tests are exact and need no waiting.
"""

from stereorig.core.rig.events import (  # noqa: F401
    ACCURACY_TARGET_RANGE_PCT,
    DEFAULT_ACCURACY_TARGET_PCT,
    DEFAULT_WORKING_DISTANCE_M,
    MISALIGNMENT_KEYS,
    SAME_DISTANCE_M,
    TRUE_CALIBRATION,
    WORKING_DISTANCE_RANGE_M,
    RigEvents,
)
from stereorig.core.rig.model import Rig  # noqa: F401
