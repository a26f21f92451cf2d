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


class WriteError(StereorigError):
    """A file could not be written because of where it goes: the disk is full, the folder is on a
    read-only disk, or it is not ours to write. ``str()`` is one sentence naming the folder, what
    was kept (``with_kept``) and what to do; ``errno`` is the OSError's."""

    REASONS = {
        "ENOSPC": ("the disk is full", "free some space on that disk or choose a folder on another one"),
        "EDQUOT": ("the disk quota is used up", "free some space or choose a folder on another disk"),
        "EROFS": ("the folder is on a read-only disk", "choose a folder on a disk that can be written"),
        "EACCES": ("this user may not write there", "choose a folder you can write to"),
        "EPERM": ("this user may not write there", "choose a folder you can write to"),
    }

    def __init__(self, folder, errno_name: str, kept: str = "", errno: int | None = None):
        import errno as _errno

        self.folder, self.errno_name, self.kept = folder, errno_name, kept
        self.errno = errno if errno is not None else getattr(_errno, errno_name, None)
        reason, advice = self.REASONS.get(errno_name, (errno_name, "choose another folder"))
        self.reason, self.advice = reason, advice
        super().__init__(f"cannot write in {folder}: {reason}; {kept + '; ' if kept else ''}{advice}")

    def with_kept(self, kept: str) -> "WriteError":
        """The same error saying what was kept (``raise e.with_kept("2 pairs kept") from e``)."""
        return WriteError(self.folder, self.errno_name, kept, self.errno)
