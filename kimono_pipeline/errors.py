"""The package's error types.

Every error a user can fix (a bad file, field or value) is an :class:`InputError`,
whose message names the file and the field and what was expected; the command line
prints it on one line and exits 2. Anything else (an ``IndexError``, a numpy
message) is a bug and keeps its traceback. Each stage raises its own subclass, so
a caller can tell which stage refused.

``InputError`` derives from ``ValueError``: code that caught a ``ValueError`` from
a stage keeps working.
"""

__all__ = [
    "InputError",
    "ManifestError",
    "SizingError",
    "LayoutError",
    "RowsError",
    "RegistrationError",
    "CorrespondError",
    "PartsError",
    "EdgeSetError",
    "LibraryError",
    "FitError",
    "TextureError",
    "RequestError",
    "GarmentError",
]


class InputError(ValueError):
    """Bad input the user can fix; the message names the file, the field and what was expected."""


class ManifestError(InputError):
    """A bad manifest or config; the message names file, row/key and field."""


class SizingError(InputError):
    """A body that the formulas or the bolt cannot serve; the message names why."""


class LayoutError(InputError):
    """The dimensions do not fit on the bolt; the message names what is short."""


class RowsError(InputError):
    """Dimensions that the key rows need are missing."""


class RegistrationError(InputError):
    """An implausible registration; the message says which figure failed."""


class CorrespondError(InputError):
    """The scan cannot be put into correspondence (e.g. an opening is missing)."""


class PartsError(InputError):
    """A parts definition that does not fit the template (names the key)."""


class EdgeSetError(InputError):
    """An edge set that is not a measuring line of the template (names it)."""


class LibraryError(InputError):
    """A scan that cannot go into the library, or a library that cannot be built."""


class FitError(InputError):
    """A body the library cannot fit (names the measurement and the range)."""


class TextureError(InputError):
    """A texture correction that cannot be done (names what is missing)."""


class RequestError(InputError):
    """A bad request: ``field`` names the part at fault; answered with ``status``."""

    def __init__(self, message: str, field: str | None = None, status: int = 400):
        super().__init__(message)
        self.field, self.status = field, status


class GarmentError(InputError):
    """A body whose garment cannot be built with the given spec."""
