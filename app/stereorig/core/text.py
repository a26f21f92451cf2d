"""Figures in words: how numbers are written where a technician reads them."""

from __future__ import annotations


def signed(v: float, digits: int) -> str:
    """A signed figure with *digits* decimals; one that rounds to zero is "0.00", not "-0.00"
    (a rig that had not moved read "-0.00 px (roll +0.01°, pitch -0.00°)")."""
    text = f"{v:+.{digits}f}"
    return text if float(text) != 0 else f"{0:.{digits}f}"
