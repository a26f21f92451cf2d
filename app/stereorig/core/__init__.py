"""The processing core: sources, boards, calibration, rectification, matching, reconstruction,
formats and sessions. Imports no Qt (a test proves it)."""
