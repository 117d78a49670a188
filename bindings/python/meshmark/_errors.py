"""The exceptions of meshmark.

Every failure of the C++ core arrives as a :class:`meshmark.Error` (or one of
its subclasses) carrying the core's message; ``.status`` names the core's
status code (``"invalid_mesh"``, ``"capacity"``, ...) and ``.code`` is its
number (the same numbers as the C ABI's ``meshmark_status``).
"""

from __future__ import annotations

__all__ = [
    "Error",
    "InvalidInputError",
    "CapacityError",
    "RecordError",
    "NotDetectedError",
    "FileError",
    "MeshmarkWarning",
]

# meshmark::Status (meshmark.hpp)
_STATUS_NAMES = {
    0: "ok",
    1: "invalid_argument",
    2: "invalid_mesh",
    3: "invalid_record",
    4: "capacity",
    5: "io_error",
    6: "not_detected",
    7: "internal",
}


class Error(Exception):
    """Base class of every meshmark error."""

    #: default status for errors raised by the Python layer itself
    default_status = "internal"

    def __init__(self, message: str, *, status: str | None = None, code: int | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.status = status if status is not None else self.default_status
        if code is None:
            code = next((c for c, n in _STATUS_NAMES.items() if n == self.status), 7)
        self.code = code

    def __str__(self) -> str:
        return self.message


class InvalidInputError(Error, ValueError):
    """The mesh or an argument is unusable (bad shape, dtype, NaN, index out of range, bad mesh...)."""

    default_status = "invalid_argument"


class CapacityError(Error):
    """The mesh cannot carry the requested payload."""

    default_status = "capacity"


class RecordError(Error, ValueError):
    """The record is malformed, damaged, of an unknown version, or does not belong to this mesh."""

    default_status = "invalid_record"


class NotDetectedError(Error):
    """No watermark of this record was found on the mesh (raised by recover)."""

    default_status = "not_detected"


class FileError(Error, OSError):
    """A file could not be read or written."""

    default_status = "io_error"


class MeshmarkWarning(UserWarning):
    """A warning reported by the core (e.g. a mesh with several components)."""


_CLASSES = {
    1: InvalidInputError,
    2: InvalidInputError,
    3: RecordError,
    4: CapacityError,
    5: FileError,
    6: NotDetectedError,
}


def _from_status(code: int, message: str) -> Error:
    """Builds the exception for a meshmark::Error (called by the extension)."""
    cls = _CLASSES.get(code, Error)
    return cls(message, status=_STATUS_NAMES.get(code, "internal"), code=code)


for _cls in (Error, InvalidInputError, CapacityError, RecordError, NotDetectedError, FileError, MeshmarkWarning):
    _cls.__module__ = "meshmark"
del _cls
