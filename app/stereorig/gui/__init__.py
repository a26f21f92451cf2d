"""The desktop window (PySide6 + pyqtgraph) over the core."""
