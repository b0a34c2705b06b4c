"""Headless renders of a textured kimono and of its parts laid on the bolt.

A small z-buffer rasteriser in numpy: orthographic views (front: from +Z, the
wearer's front; back: from -Z), the bolt's print evaluated at every pixel from
the interpolated bolt UV (:func:`kimono_pipeline.texture.prints.bolt_color`, so the
motifs are exact at any resolution), Lambert shading, double-sided. No GPU,
no display, byte-identical output. Lengths in cm.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import TextureError
from ..io import load_library, load_ply, png_bytes
from .prints import bolt_color

#: Light direction (toward the light), view space: from the upper front left.
LIGHT = np.array([-0.35, 0.45, 0.82])
#: Share of the shading that does not depend on the light (Lambert adds the rest).
AMBIENT = 0.35
#: Scale of the bolt layout images, px per cm.
LAYOUT_PX = 3.0


def _raster(P: np.ndarray, F: np.ndarray, width: int, height: int):
    """Face id and barycentrics per pixel of triangles ``P`` ((n, 3): pixel x, pixel y, depth).

    Vectorised: every (face, pixel of its bounding box) pair at once; per pixel the
    nearest face wins (the larger depth; on a tie the first face).
    """
    T = P[F]
    lo = np.clip(np.floor(T[:, :, :2].min(axis=1)).astype(np.int64), 0, [width - 1, height - 1])
    hi = np.clip(np.ceil(T[:, :, :2].max(axis=1)).astype(np.int64), 0, [width - 1, height - 1])
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    ok = (np.abs(den) > 1e-12) & (hi >= lo).all(axis=1)
    nx = np.where(ok, hi[:, 0] - lo[:, 0] + 1, 0)
    ny = np.where(ok, hi[:, 1] - lo[:, 1] + 1, 0)
    counts = nx * ny
    f = np.repeat(np.arange(len(F)), counts)
    k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    x = lo[f, 0] + k % nx[f]
    y = lo[f, 1] + k // nx[f]
    xs, ys = x + 0.5, y + 0.5
    d = np.where(ok, den, 1.0)[f]
    w0 = ((b[f, 1] - c[f, 1]) * (xs - c[f, 0]) + (c[f, 0] - b[f, 0]) * (ys - c[f, 1])) / d
    w1 = ((c[f, 1] - a[f, 1]) * (xs - c[f, 0]) + (a[f, 0] - c[f, 0]) * (ys - c[f, 1])) / d
    w2 = 1.0 - w0 - w1
    inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
    f, x, y, w0, w1, w2 = (q[inside] for q in (f, x, y, w0, w1, w2))
    z = w0 * a[f, 2] + w1 * b[f, 2] + w2 * c[f, 2]
    pix = y * width + x
    order = np.lexsort((-f, z, pix))  # per pixel: depth ascending, then the first face last
    last = np.r_[pix[order][1:] != pix[order][:-1], True]
    win = order[last]
    face = np.full(height * width, -1, dtype=np.int64)
    bary = np.zeros((height * width, 3))
    face[pix[win]] = f[win]
    bary[pix[win]] = np.column_stack([w0[win], w1[win], w2[win]])
    return face.reshape(height, width), bary.reshape(height, width, 3)


#: Samples per pixel along each axis: the print is averaged over them (no moire).
SUPERSAMPLE = 3


def _downsample(img: np.ndarray, k: int) -> np.ndarray:
    h, w = (img.shape[0] // k) * k, (img.shape[1] // k) * k
    return img[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def render_all(V, F, uv_sets: dict, patterns, *, view: str = "front", px_per_cm: float = 4.0) -> dict:
    """Orthographic renders of one view for every UV set and pattern.

    The mesh is rasterised once (the pixels' faces and barycentrics do not
    depend on the UV); each image then looks up its print, averaged over
    :data:`SUPERSAMPLE` x :data:`SUPERSAMPLE` samples per pixel.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm, template frame (+Y up, +Z the wearer's front).
    F : (m, 3) int
    uv_sets : dict
        Name -> (m, 3, 2) float bolt UV per face corner, cm.
    patterns : sequence of str
        Names in :data:`kimono_pipeline.texture.prints.PATTERNS`.
    view : {"front", "back"}
        Seen from +Z (the wearer's front) or from -Z.
    px_per_cm : float
        Image scale (the motifs show at this many pixels per cm).

    Returns
    -------
    dict
        ``{(uv name, pattern): (h, w, 3) uint8}``: the mesh's extent in x and y
        and a 2 cm margin on every side, at ``px_per_cm``, on a near-white ground.

    Raises
    ------
    ValueError
        When ``view`` is neither ``"front"`` nor ``"back"``.
    TextureError
        When a pattern is not one of the prints.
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
    """Orthographic render of one UV set with one pattern (:func:`render_all` of one image).

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm, template frame.
    F : (m, 3) int
    uv_corners : (m, 3, 2) float
        Bolt UV per face corner, cm.
    pattern : str
        One of :data:`kimono_pipeline.texture.prints.PATTERNS`.
    view : {"front", "back"}
    px_per_cm : float
        Image scale.

    Returns
    -------
    (h, w, 3) uint8

    Raises
    ------
    ValueError
        When ``view`` is neither ``"front"`` nor ``"back"``.
    TextureError
        When ``pattern`` is not one of the prints.
    """
    return render_all(V, F, {"uv": uv_corners}, [pattern], view=view, px_per_cm=px_per_cm)[("uv", pattern)]


def bolt_layout(F, uv_corners, patterns, *, bolt_width: float, length: float, px_per_cm: float = 3.0) -> dict:
    """Images of the bolt with the cloth each face shows printed and the rest faded.

    The rest of the bolt is what no face shows: seam allowances, the cloth
    folded out of sight. One raster serves all patterns.

    Parameters
    ----------
    F : (m, 3) int
        The faces (only their number is read: each face is drawn from its own corners).
    uv_corners : (m, 3, 2) float
        Bolt UV per face corner, cm.
    patterns : sequence of str
        Names in :data:`kimono_pipeline.texture.prints.PATTERNS`.
    bolt_width, length : float
        The extent drawn across (u) and along (v) the bolt from its origin, cm.
    px_per_cm : float
        Image scale.

    Returns
    -------
    dict
        ``{pattern: (h, w, 3) uint8}``, u across the image and v up it:
        ``h = ceil(length * px_per_cm)``, ``w = ceil(bolt_width * px_per_cm)``.

    Raises
    ------
    TextureError
        When a pattern is not one of the prints.
    """
    F = np.asarray(F)
    uv = np.asarray(uv_corners, dtype=np.float64)
    width, height = int(np.ceil(bolt_width * px_per_cm)), int(np.ceil(length * px_per_cm))
    P = np.concatenate(
        [uv[:, :, 0:1] * px_per_cm, (length - uv[:, :, 1:2]) * px_per_cm, np.zeros((len(F), 3, 1))], 2
    )
    face, _ = _raster(P.reshape(-1, 3), np.arange(3 * len(F)).reshape(-1, 3), width, height)
    u = (np.arange(width) + 0.5) / px_per_cm
    v = length - (np.arange(height) + 0.5) / px_per_cm
    U, Vv = np.meshgrid(u, v)
    out = {}
    for pattern in patterns:
        cloth = bolt_color(np.column_stack([U.ravel(), Vv.ravel()]), pattern).reshape(height, width, 3)
        img = 0.35 * cloth + 0.65
        img[face >= 0] = cloth[face >= 0]
        out[pattern] = np.round(255 * img).astype(np.uint8)
    return out


def run(fitted_ply, uv_npy, library_npz, out_dir, *, px_per_cm: float, patterns, corrected_ply=None) -> list:
    """Stage ``render_texture``: renders before and after the texture correction, and the bolt layouts.

    Front and back, before (the fitted mesh, the library's UV) and after (the
    corrected UV, on ``corrected_ply`` when the texture stage relaxed the mesh
    toward cloth), for every pattern; and the parts laid on the bolt.

    Writes ``<pattern>_<before|after>_<front|back>.png`` (at ``px_per_cm``) and
    ``bolt_<pattern>_<before|after>.png`` (at :data:`LAYOUT_PX`, the bolt's length
    left to right) into ``out_dir``, each PNG with its scale in its pHYs chunk.
    The folder is built beside ``out_dir`` and renamed into place, so a failure
    leaves no half-written folder.

    Parameters
    ----------
    fitted_ply : str or path-like
        The fitted kimono (``kimono.ply`` of the fit stage), cm.
    uv_npy : str or path-like
        The corrected UV (``uv_corners.npy`` of the texture stage), (m, 3, 2) float, cm.
    library_npz : str or path-like
        The library; its ``uv_corners`` are the UV before.
    out_dir : str or path-like
    px_per_cm : float
        Scale of the renders.
    patterns : sequence of str
        Names in :data:`kimono_pipeline.texture.prints.PATTERNS`.
    corrected_ply : str or path-like, optional
        The mesh the corrected UV is for (``kimono.ply`` of the texture stage);
        default: the fitted mesh.

    Returns
    -------
    list of str
        The names of the files written, sorted.

    Raises
    ------
    TextureError
        When the UV's shape is not the library's, ``corrected_ply`` has other
        faces than ``fitted_ply``, or a pattern is not one of the prints.
    FitError
        For a missing, unreadable or incomplete library.
    ManifestError
        For a missing or unreadable PLY.
    """

    lib = load_library(library_npz)
    _, V, F = load_ply(fitted_ply)
    after = np.load(uv_npy)
    if after.shape != lib["uv_corners"].shape:
        raise TextureError(f"{uv_npy}: expected UV of shape {lib['uv_corners'].shape}, got {after.shape}")
    V_after = V
    if corrected_ply is not None:
        _, V_after, F_after = load_ply(corrected_ply)
        if not np.array_equal(F_after, F):
            raise TextureError(f"{corrected_ply}: not the faces of {fitted_ply}")
    images, scale = {}, {}
    uv_sets = {"before": lib["uv_corners"], "after": after}
    # one rasterisation per mesh and view: both UV sets share the fitted mesh unless relaxed
    meshes = (
        [(V, uv_sets)] if V_after is V else [(V, {"before": uv_sets["before"]}), (V_after, {"after": after})]
    )
    for view in ("front", "back"):
        for mesh, sets in meshes:
            for (when, pattern), im in render_all(
                mesh, F, sets, patterns, view=view, px_per_cm=px_per_cm
            ).items():
                images[f"{pattern}_{when}_{view}.png"] = im
                scale[f"{pattern}_{when}_{view}.png"] = px_per_cm
    for when, uv in uv_sets.items():
        width, length = float(np.ceil(uv[..., 0].max() + 1.0)), float(np.ceil(uv[..., 1].max() + 2.0))
        layouts = bolt_layout(F, uv, patterns, bolt_width=width, length=length, px_per_cm=LAYOUT_PX)
        for pattern, im in layouts.items():
            # drawn as a cutting layout is: the bolt unrolled left to right
            images[f"bolt_{pattern}_{when}.png"] = np.ascontiguousarray(np.rot90(im, k=-1))
            scale[f"bolt_{pattern}_{when}.png"] = LAYOUT_PX
    out = Path(out_dir)
    tmp = out.with_name(f".{out.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for name, im in sorted(images.items()):
        (tmp / name).write_bytes(png_bytes(im, px_per_cm=scale[name]))
    shutil.rmtree(out, ignore_errors=True)
    os.replace(tmp, out)
    return sorted(images)
