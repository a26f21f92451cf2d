"""The rig's signals and the settings it owns, with their valid ranges declared once."""

from __future__ import annotations

from psygnal import Signal, SignalGroup

MISALIGNMENT_KEYS = ("roll_deg", "pitch_deg", "toe_in_deg", "vertical_offset_mm")
SAME_DISTANCE_M = 5e-4  # range rows closer than this are the same tape distance
TRUE_CALIBRATION = "true calibration of the synthetic rig"
# the settings the rig owns, with their valid ranges, declared once: the widgets' spin boxes,
# the command line and the settings file read them from here
DEFAULT_WORKING_DISTANCE_M = 2.0
WORKING_DISTANCE_RANGE_M = (0.05, 100.0)  # where the technician will measure
DEFAULT_ACCURACY_TARGET_PCT = 0.5
ACCURACY_TARGET_RANGE_PCT = (0.001, 50.0)  # the depth σ the capture aims at, % of the distance


class RigEvents(SignalGroup):
    """The rig's signals; see the module docstring for when each is emitted."""

    sourceChanged = Signal(str)
    sourceFailed = Signal(str)
    sourceRecovered = Signal()
    calibrationChanged = Signal(object)
    outcomeChanged = Signal(object)
    sessionChanged = Signal(object)
    pairsChanged = Signal(object)
    matcherChanged = Signal(object)
    syntheticChanged = Signal(dict)
    rangeRowsChanged = Signal(tuple)
    workingDistanceChanged = Signal(float)
    accuracyTargetChanged = Signal(float)
    healthRecorded = Signal(list)
    resultReady = Signal(str)
