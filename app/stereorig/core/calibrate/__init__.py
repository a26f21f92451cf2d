"""Calibration: boards and their rendering, capture sessions, quality checks, alignment gauges
and the stereo solve."""
