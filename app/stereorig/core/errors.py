"""Typed errors whose message is a sentence a technician understands."""


class StereorigError(Exception):
    """Base of every error the core raises on purpose: its str() is meant for the user."""


class SourceError(StereorigError):
    """A frame source could not be opened or stopped delivering frames."""


class BoardError(StereorigError):
    """A calibration target specification is invalid."""


class CalibrationError(StereorigError):
    """Calibration could not produce a trustworthy result."""


class RigLayoutError(CalibrationError):
    """The cameras are swapped, the same, or one above the other; ``swapped`` says which."""

    def __init__(self, message: str, swapped: bool = False):
        super().__init__(message)
        self.swapped = swapped


class FormatError(StereorigError):
    """A file could not be read or written in the expected format."""


class MatcherError(StereorigError):
    """Matcher parameters are invalid."""


class SessionError(StereorigError):
    """A capture session folder or manifest is invalid."""


class Cancelled(StereorigError):
    """A long job was cancelled by the user."""
