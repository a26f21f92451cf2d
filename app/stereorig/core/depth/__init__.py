"""Depth: rectification, matching, reconstruction, the live depth pipeline, scenes and the range check."""
