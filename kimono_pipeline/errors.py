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
    """Bad input the user can fix: a file, field or value. The message names the file, the
    field and what was expected, in one line; the command line prints it and exits 2.
    Derives from ``ValueError``.
    """


class ManifestError(InputError):
    """A bad manifest, config.yaml, scan directory or meta.yaml (:mod:`kimono_pipeline.config`,
    :mod:`kimono_pipeline.scan.files`); the message names the file, the row or key and the
    field.
    """


class SizingError(InputError):
    """A body that the sizing formulas or the bolt cannot serve
    (:mod:`kimono_pipeline.tailoring.sizing`): a measurement outside its realistic range, an
    unknown formula, or a body too large for the bolt's width; the message names why.
    """


class LayoutError(InputError):
    """Tailoring dimensions whose pieces do not fit on the bolt
    (:func:`kimono_pipeline.tailoring.bolt.cutting_layout`); the message names the piece or
    the length that is short.
    """


class RowsError(InputError):
    """Tailoring dimensions that lack a dimension the key rows need
    (:func:`kimono_pipeline.mesh.rows.key_row_depths`); the message names it.
    """


class RegistrationError(InputError):
    """A scan whose unit cannot be told from its size, or whose registration into the template
    frame is implausible (:mod:`kimono_pipeline.scan.register`); the message says which
    figure failed.
    """


class CorrespondError(InputError):
    """A scan or template that cannot be put into correspondence, e.g. an opening is missing or
    a setting is unknown; the message names what.
    """


class PartsError(InputError):
    """A parts definition that does not fit the template; the message names the key."""


class EdgeSetError(InputError):
    """An edge set that is not a measuring line of the template; the message names the edge set."""


class LibraryError(InputError):
    """A scan that cannot go into the library, or a library that cannot be built; the message
    names the scan or the file.
    """


class FitError(InputError):
    """A body the library cannot fit, or a library file that cannot be read; the message names
    the measurement and its range, or the file.
    """


class TextureError(InputError):
    """A texture correction that cannot be done (an unknown pattern or method, a bad setting,
    UV of the wrong shape); the message names what is missing or wrong.
    """


class RequestError(InputError):
    """A bad request to the try-on server: ``field`` names the part of the request at fault
    (None: the request as a whole) and ``status`` is the HTTP status it is answered with
    (400 by default; 422 for a well-formed body the kimono cannot be made for).
    """

    def __init__(self, message: str, field: str | None = None, status: int = 400):
        super().__init__(message)
        self.field, self.status = field, status


class GarmentError(InputError):
    """A body whose synthetic garment cannot be built with the given spec; the message names
    the geometry that fails.
    """
