"""The try-on server: a fitter and UV solver made once, a Flask app answering
bodies with textured glb, and the pages (``web/``)."""

from .app import TryOn, create_app, run

__all__ = [
    "create_app",
    "run",
    "TryOn",
]
