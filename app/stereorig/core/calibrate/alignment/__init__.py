"""Lining the cameras up (the Align step): ``gauges`` (vertical offset, roll, scale, focus and
brightness of a pair, the advice, the edge view), ``matches`` (the point pairs they are read
from: the board's corners or feature matches, their robust fit, the swapped-cameras check),
``views`` (what the step draws in each mode) and ``live`` (the gauges as a live-loop consumer,
the median over a replay's pairs). Their public names are re-exported here."""

from stereorig.core.calibrate.alignment.gauges import (
    AlignmentReport,
    AlignTolerance,
    analyse,
    edge_view,
    judge,
    swap_sentence,
    too_few_sentence,
)
from stereorig.core.calibrate.alignment.live import AlignAnalysis, AlignResult
from stereorig.core.calibrate.alignment.matches import (
    BOARD,
    FEATURES,
    MIN_CONSISTENT,
    PointPairs,
    board_pairs,
    feature_pairs,
    fit_vertical,
)
from stereorig.core.calibrate.alignment.views import (
    ALIGN_MODES,
    SINGLE_VIEW_MODES,
    AlignDisplay,
    AlignFrame,
    anaglyph,
    blend,
    edge_rgb,
)

__all__ = [
    "ALIGN_MODES",
    "BOARD",
    "FEATURES",
    "MIN_CONSISTENT",
    "SINGLE_VIEW_MODES",
    "AlignAnalysis",
    "AlignDisplay",
    "AlignFrame",
    "AlignResult",
    "AlignTolerance",
    "AlignmentReport",
    "PointPairs",
    "anaglyph",
    "analyse",
    "blend",
    "board_pairs",
    "edge_rgb",
    "edge_view",
    "feature_pairs",
    "fit_vertical",
    "judge",
    "swap_sentence",
    "too_few_sentence",
]
