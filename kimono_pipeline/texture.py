"""Bolt textures at physical scale: colour as a function of bolt UV (cm).

The scanner samples :func:`bolt_color` to colour scan vertices; the images for
the texture-correction stage render the same patterns to PNG.
"""

from __future__ import annotations

import numpy as np

#: Repeat of the check used for measuring, cm.
CHECK_CM = 4.0


def bolt_color(uv: np.ndarray, pattern: str = "yagasuri") -> np.ndarray:
    """RGB in [0, 1] ((n, 3) float) of the bolt at ``uv`` ((n, 2) float, cm).

    ``"check"``: a two-colour check of :data:`CHECK_CM` cm squares.
    ``"yagasuri"``: arrow-feather stripes, 6 cm wide columns, 8 cm repeat,
    alternating direction, on a cream ground (a traditional repeat).
    """
    uv = np.asarray(uv, dtype=float)
    u, v = uv[:, 0], uv[:, 1]
    if pattern == "check":
        odd = (np.floor(u / CHECK_CM) + np.floor(v / CHECK_CM)) % 2
        return np.where(odd[:, None] > 0, [0.15, 0.2, 0.45], [0.92, 0.9, 0.82])
    if pattern == "yagasuri":
        col = np.floor(u / 6.0)
        x = (u / 6.0) - col  # 0..1 across the column
        sign = np.where(col % 2 == 0, 1.0, -1.0)
        phase = (v / 8.0 + sign * 0.5 * np.abs(x - 0.5)) % 1.0
        feather = phase < 0.5
        base = np.array([0.93, 0.89, 0.80])
        ink = np.array([0.45, 0.12, 0.25])
        out = np.where(feather[:, None], ink, base)
        edge = np.abs(x - 0.5) > 0.46  # thin column lines
        return np.where(edge[:, None], [0.2, 0.1, 0.15], out)
    raise ValueError(f"pattern must be 'check' or 'yagasuri', got {pattern!r}")
