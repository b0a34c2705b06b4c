"""Headless renders of a textured kimono and of its parts laid on the bolt.

A small z-buffer rasteriser in numpy: orthographic views (front: from +Z, the
wearer's front; back: from -Z), the bolt's print evaluated at every pixel from
the interpolated bolt UV (:func:`kimono_pipeline.texture.bolt_color`, so the
motifs are exact at any resolution), Lambert shading, double-sided. No GPU,
no display, byte-identical output. Lengths in cm.
"""

from __future__ import annotations

import numpy as np

from .texture import bolt_color

#: Light direction (toward the light), view space: from the upper front left.
LIGHT = np.array([-0.35, 0.45, 0.82])
AMBIENT = 0.35
#: Scale of the bolt layout images, px per cm.
LAYOUT_PX = 4.0


def _raster(P: np.ndarray, F: np.ndarray, width: int, height: int):
    """Face id and barycentrics per pixel of triangles ``P`` ((n, 3): pixel x, pixel y, depth)."""
    face = np.full((height, width), -1, dtype=np.int64)
    bary = np.zeros((height, width, 3))
    zbuf = np.full((height, width), -np.inf)
    T = P[F]
    lo = np.floor(T[:, :, :2].min(axis=1)).astype(int)
    hi = np.ceil(T[:, :, :2].max(axis=1)).astype(int)
    lo = np.clip(lo, 0, [width - 1, height - 1])
    hi = np.clip(hi, 0, [width - 1, height - 1])
    for f in range(len(F)):
        (x0, y0), (x1, y1) = lo[f], hi[f]
        if x1 < x0 or y1 < y0:
            continue
        xs, ys = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        a, b, c = T[f]
        den = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
        if abs(den) < 1e-12:
            continue
        w0 = ((b[1] - c[1]) * (xs - c[0]) + (c[0] - b[0]) * (ys - c[1])) / den
        w1 = ((c[1] - a[1]) * (xs - c[0]) + (a[0] - c[0]) * (ys - c[1])) / den
        w2 = 1.0 - w0 - w1
        inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
        if not inside.any():
            continue
        z = w0 * a[2] + w1 * b[2] + w2 * c[2]
        yy, xx = ys.astype(int), xs.astype(int)
        win = inside & (z > zbuf[yy, xx])
        yy, xx = yy[win], xx[win]
        zbuf[yy, xx] = z[win]
        face[yy, xx] = f
        bary[yy, xx] = np.stack([w0[win], w1[win], w2[win]], axis=1)
    return face, bary


#: Samples per pixel along each axis: the print is averaged over them (no moire).
SUPERSAMPLE = 3


def _downsample(img: np.ndarray, k: int) -> np.ndarray:
    h, w = (img.shape[0] // k) * k, (img.shape[1] // k) * k
    return img[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def render_all(V, F, uv_sets: dict, patterns, *, view: str = "front", px_per_cm: float = 4.0) -> dict:
    """Orthographic renders of one view for every UV set and pattern.

    Returns ``{(uv name, pattern): (h, w, 3) uint8}``.

    The mesh is rasterised once (the pixels' faces and barycentrics do not
    depend on the UV); each image then looks up its print.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm, template frame (+Y up, +Z the wearer's front).
    F : (m, 3) int
    uv_sets : dict
        Name -> (m, 3, 2) float bolt UV per face corner, cm.
    patterns : sequence of str
        Names in :data:`kimono_pipeline.texture.PATTERNS`.
    view : {"front", "back"}
    px_per_cm : float
        Image scale (the motifs show at this many pixels per cm).
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if view not in ("front", "back"):
        raise ValueError(f"view: expected 'front' or 'back', got {view!r}")
    sx = 1.0 if view == "front" else -1.0
    px = px_per_cm * SUPERSAMPLE
    lo, hi = V.min(axis=0) - 2.0, V.max(axis=0) + 2.0
    width = int(np.ceil((hi[0] - lo[0]) * px))
    height = int(np.ceil((hi[1] - lo[1]) * px))
    x = (V[:, 0] - lo[0]) if sx > 0 else (hi[0] - V[:, 0])
    P = np.column_stack([x * px, (hi[1] - V[:, 1]) * px, sx * V[:, 2]])
    face, bary = _raster(P, F, width, height)
    hit = face >= 0
    f = face[hit]
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    light = LIGHT / np.linalg.norm(LIGHT)
    shade = AMBIENT + (1 - AMBIENT) * np.abs((n * np.array([sx, 1.0, sx]))[f] @ light)
    out = {}
    for name, uv_corners in uv_sets.items():
        uv = np.einsum("pk,pkc->pc", bary[hit], np.asarray(uv_corners, dtype=np.float64)[f])
        for pattern in patterns:
            img = np.full((height, width, 3), 0.97)
            img[hit] = bolt_color(uv, pattern) * shade[:, None]
            out[(name, pattern)] = np.round(255 * np.clip(_downsample(img, SUPERSAMPLE), 0, 1)).astype(
                np.uint8
            )
    return out


def render(V, F, uv_corners, pattern: str, *, view: str = "front", px_per_cm: float = 4.0) -> np.ndarray:
    """(h, w, 3) uint8 render of one UV set with one pattern (see :func:`render_all`)."""
    return render_all(V, F, {"uv": uv_corners}, [pattern], view=view, px_per_cm=px_per_cm)[("uv", pattern)]


def bolt_layout(F, uv_corners, pattern: str, *, bolt_width: float, length: float, px_per_cm: float = 2.0):
    """(h, w, 3) uint8: the bolt (u across, v up the image) with the cloth each face
    shows printed and the rest of the bolt (seam allowances, folds) faded."""
    F = np.asarray(F)
    uv = np.asarray(uv_corners, dtype=np.float64)
    px_per_cm = px_per_cm * SUPERSAMPLE
    width, height = int(np.ceil(bolt_width * px_per_cm)), int(np.ceil(length * px_per_cm))
    P = np.concatenate(
        [uv[:, :, 0:1] * px_per_cm, (length - uv[:, :, 1:2]) * px_per_cm, np.zeros((len(F), 3, 1))], 2
    )
    face, bary = _raster(P.reshape(-1, 3), np.arange(3 * len(F)).reshape(-1, 3), width, height)
    u = (np.arange(width) + 0.5) / px_per_cm
    v = length - (np.arange(height) + 0.5) / px_per_cm
    U, Vv = np.meshgrid(u, v)
    cloth = bolt_color(np.column_stack([U.ravel(), Vv.ravel()]), pattern).reshape(height, width, 3)
    img = 0.35 * cloth + 0.65
    img[face >= 0] = cloth[face >= 0]
    return np.round(255 * _downsample(img, SUPERSAMPLE)).astype(np.uint8)


def run(fitted_ply, uv_npy, library_npz, out_dir, *, px_per_cm: float, patterns) -> list:
    """Stage ``render_texture``: front and back, before (the library's UV) and after
    (the corrected UV), for every pattern; and the parts laid on the bolt.

    Writes ``<pattern>_<before|after>_<front|back>.png`` and
    ``bolt_<pattern>_<before|after>.png`` into ``out_dir`` (built beside it and
    renamed into place, so a failure leaves no half-written folder).
    """
    import os  # noqa: PLC0415
    import shutil  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    from .fit import load_library  # noqa: PLC0415
    from .manifest import load_ply  # noqa: PLC0415
    from .texture import png_bytes  # noqa: PLC0415

    lib = load_library(library_npz)
    _, V, F = load_ply(fitted_ply)
    after = np.load(uv_npy)
    if after.shape != lib["uv_corners"].shape:
        raise ValueError(f"{uv_npy}: expected UV of shape {lib['uv_corners'].shape}, got {after.shape}")
    images, scale = {}, {}
    uv_sets = {"before": lib["uv_corners"], "after": after}
    for view in ("front", "back"):
        for (when, pattern), im in render_all(
            V, F, uv_sets, patterns, view=view, px_per_cm=px_per_cm
        ).items():
            images[f"{pattern}_{when}_{view}.png"] = im
            scale[f"{pattern}_{when}_{view}.png"] = px_per_cm
    for when, uv in uv_sets.items():
        width, length = float(np.ceil(uv[..., 0].max() + 1.0)), float(np.ceil(uv[..., 1].max() + 2.0))
        for pattern in patterns:
            name = f"bolt_{pattern}_{when}.png"
            images[name] = bolt_layout(F, uv, pattern, bolt_width=width, length=length, px_per_cm=LAYOUT_PX)
            scale[name] = LAYOUT_PX
    out = Path(out_dir)
    tmp = out.with_name(f".{out.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name, im in sorted(images.items()):
        (tmp / name).write_bytes(png_bytes(im, px_per_cm=scale[name]))
    shutil.rmtree(out, ignore_errors=True)
    os.replace(tmp, out)
    return sorted(images)
