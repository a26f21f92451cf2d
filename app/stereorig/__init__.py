"""stereorig: two USB webcams on a bar as a calibrated, live depth camera."""

__version__ = "0.1.0"
