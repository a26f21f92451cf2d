"""Acquisition: frame sources (cameras, replay, the synthetic rig), the factory that builds
them from specs, and the live loop."""
