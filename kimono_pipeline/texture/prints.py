"""Bolt prints at physical scale: colour as a function of bolt UV (cm; u across the bolt, v along it).

The scanner samples :func:`bolt_color` to colour scan vertices; the texture
stage renders the same prints to PNG."""

from __future__ import annotations

import numpy as np

from ..errors import TextureError

#: Repeat of the check used for measuring, cm.
CHECK_CM = 4.0
#: Radius of one seigaiha (青海波) wave, cm.
SEIGAIHA_CM = 3.0
#: Side of the triangles of the asanoha (麻の葉) lattice, cm.
ASANOHA_CM = 3.0
#: Half-width of the asanoha lines, cm.
ASANOHA_LINE_CM = 0.1

#: The prints :func:`bolt_color` knows.
PATTERNS = ("check", "yagasuri", "asanoha", "seigaiha")

#: One exact repeat of each pattern, (weft, warp) cm: an image of it, tiled,
#: is the whole bolt (asanoha's lattice repeats over a side x twice its height).
TILE_CM = {
    "check": (2 * CHECK_CM, 2 * CHECK_CM),
    "yagasuri": (12.0, 8.0),
    "asanoha": (ASANOHA_CM, ASANOHA_CM * np.sqrt(3)),
    "seigaiha": (2 * SEIGAIHA_CM, SEIGAIHA_CM),
}


def bolt_color(uv: np.ndarray, pattern: str = "yagasuri") -> np.ndarray:
    """The colour of a bolt print at bolt UV points.

    ``"check"``: a two-colour check of :data:`CHECK_CM` cm squares.
    ``"yagasuri"``: arrow-feather stripes, 6 cm wide columns, 8 cm repeat,
    alternating direction, on a cream ground (a traditional repeat).
    ``"asanoha"``: hemp-leaf stars on a :data:`ASANOHA_CM` triangle lattice.
    ``"seigaiha"``: waves of :data:`SEIGAIHA_CM` cm radius.

    Parameters
    ----------
    uv : (n, 2) float
        Bolt UV, cm.
    pattern : str
        One of :data:`PATTERNS`.

    Returns
    -------
    (n, 3) float
        RGB in [0, 1].

    Raises
    ------
    TextureError
        When ``pattern`` is not one of :data:`PATTERNS`.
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
    if pattern == "asanoha":
        return _asanoha(u, v)
    if pattern == "seigaiha":
        return _seigaiha(u, v)
    raise TextureError(f"pattern must be one of {list(PATTERNS)}, got {pattern!r}")


def _asanoha(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Hemp-leaf stars: a triangle lattice plus, in every triangle, the three
    segments from its corners to its centre (white lines on indigo)."""
    a = ASANOHA_CM
    h = a * np.sqrt(3) / 2
    # lattice coordinates in the basis (a, 0), (a / 2, h): every rhombus holds two triangles
    t = v / h
    t -= np.floor(t)
    f = u / a - 0.5 * (v / h)
    f -= np.floor(f)
    upper = f + t > 1  # the second triangle of the rhombus
    # corners of the containing triangle in (f, t) rhombus coordinates
    c0 = np.where(upper[:, None], [[1.0, 1.0]], [[0.0, 0.0]])
    c1 = np.array([[1.0, 0.0]]).repeat(len(u), 0)
    c2 = np.array([[0.0, 1.0]]).repeat(len(u), 0)

    def to_cm(p):  # rhombus (f, t) -> cm offsets from the rhombus origin
        return np.stack([a * (p[:, 0] + 0.5 * p[:, 1]), h * p[:, 1]], axis=1)

    P = to_cm(np.stack([f, t], axis=1))
    C = [to_cm(c) for c in (c0, c1, c2)]
    centre = (C[0] + C[1] + C[2]) / 3

    def seg_dist(P, A, B):
        d = B - A
        s = np.clip(np.einsum("ij,ij->i", P - A, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        return np.linalg.norm(P - (A + s[:, None] * d), axis=1)

    dist = np.min(
        np.stack(
            [seg_dist(P, C[0], C[1]), seg_dist(P, C[1], C[2]), seg_dist(P, C[2], C[0])]
            + [seg_dist(P, c, centre) for c in C],
            axis=1,
        ),
        axis=1,
    )
    ground = np.array([0.12, 0.2, 0.42])
    line = np.array([0.93, 0.91, 0.86])
    return np.where((dist < ASANOHA_LINE_CM)[:, None], line, ground)


def _seigaiha(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Blue-ocean waves: rows of circles with concentric rings, each row half a
    radius above the last and offset by a radius; a lower row is drawn over the
    rows above it, so every circle shows as a fan above its neighbours."""
    r = SEIGAIHA_CM
    ring = np.zeros(len(u))
    found = np.zeros(len(u), dtype=bool)
    lowest = np.floor((v - r) / (r / 2))
    for k in range(6):  # rows whose circles can reach the point, lowest first
        row = lowest + k
        cv = row * (r / 2)
        shift = (row % 2) * r
        cu = np.round((u - shift) / (2 * r)) * 2 * r + shift
        d = np.hypot(u - cu, v - cv)
        take = ~found & (d < r)
        ring[take] = np.floor(d[take] / (r / 5))
        found |= take
    ink = np.array([0.1, 0.25, 0.45])
    ground = np.array([0.9, 0.93, 0.95])
    return np.where((ring % 2 == 1)[:, None], ink, ground)


def bolt_image(pattern: str, *, width_cm: float, length_cm: float, px_per_cm: float) -> np.ndarray:
    """An image of a ``width_cm`` x ``length_cm`` piece of the bolt from its origin, u across, v up.

    Row 0 is the top of the image, at ``v = length_cm`` (images run top-down,
    the bolt's v runs up), so UV in bolt cm / (width, length) maps onto it as
    glTF and OBJ texture coordinates expect (v = 0 at the bottom). Each pixel
    takes the print's colour at its centre.

    Parameters
    ----------
    pattern : str
        One of :data:`PATTERNS`.
    width_cm, length_cm : float
        The piece's extent across (u) and along (v) the bolt, cm.
    px_per_cm : float
        Image scale.

    Returns
    -------
    (h, w, 3) uint8
        ``h = round(length_cm * px_per_cm)``, ``w = round(width_cm * px_per_cm)``.

    Raises
    ------
    TextureError
        When ``pattern`` is not one of :data:`PATTERNS`.
    """
    w, h = int(round(width_cm * px_per_cm)), int(round(length_cm * px_per_cm))
    u = (np.arange(w) + 0.5) / px_per_cm
    v = length_cm - (np.arange(h) + 0.5) / px_per_cm
    U, Vv = np.meshgrid(u, v)
    rgb = bolt_color(np.column_stack([U.ravel(), Vv.ravel()]), pattern)
    return np.round(255 * rgb).astype(np.uint8).reshape(h, w, 3)
