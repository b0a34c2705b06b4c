"""Binary glTF 2.0 (.glb) of a kimono mesh, with named morph targets.

glTF's unit is the metre: positions (and morph offsets) are converted from the
package's cm at this edge. The bolt UV goes into ``TEXCOORD_0`` in metres of bolt
as well, or, with an embedded repeat of the print, in repeats of it (so any viewer
tiles the print at physical scale).
glTF keeps attributes per vertex, so vertices are split where the UV is
discontinuous (seams, the ohashori jump): :func:`split_by_uv` gives the template
vertex of every glTF vertex.

pygltflib writes the container; the buffer is laid out here, byte for byte the
same for the same arrays.
"""

from __future__ import annotations

import numpy as np
import pygltflib

#: cm -> m.
M_PER_CM = 0.01


def split_by_uv(F: np.ndarray, uv_corners: np.ndarray):
    """One glTF vertex per distinct (template vertex, UV) pair.

    Parameters
    ----------
    F : (m, 3) int
        Triangles, indices of template vertices.
    uv_corners : (m, 3, d) float
        UV of every face corner (d = 2; 4 for two UV sets side by side), bolt
        cm; UVs of one vertex that agree to 1e-6 count as one.

    Returns
    -------
    vertex : (k,) int64
        Template vertex of every glTF vertex.
    uv : (k, d) float64
        UV of every glTF vertex.
    faces : (m, 3) int64
        ``F`` re-indexed into the glTF vertices.
    """
    corner_v = np.asarray(F, dtype=np.int64).ravel()
    corner_uv = np.asarray(uv_corners, dtype=np.float64).reshape(len(corner_v), -1)
    # UVs of one vertex that agree to 1e-6 cm are the same point of the bolt
    key = np.column_stack([corner_v, np.round(corner_uv * 1e6).astype(np.int64)])
    # np.unique(key, axis=0) by a stable lexsort (rows in the same order, the first
    # corner of each kept): 9 ms instead of 30 ms on a kimono's 75 k corners (medians of 15)
    order = np.lexsort(key.T[::-1])
    k = key[order]
    new = np.ones(len(k), dtype=bool)
    new[1:] = (k[1:] != k[:-1]).any(axis=1)
    first = order[new]
    inv = np.empty(len(k), dtype=np.int64)
    inv[order] = np.cumsum(new) - 1
    return key[first, 0], corner_uv[first], inv.reshape(-1, 3)


def _vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    corners = F.T.ravel()  # corner 0 of every face, then 1, then 2: np.add.at's order
    N = np.column_stack([np.bincount(corners, np.tile(n[:, c], 3), len(V)) for c in range(3)])
    length = np.linalg.norm(N, axis=1, keepdims=True)
    return N / np.where(length > 0, length, 1.0)


def glb_bytes(
    V: np.ndarray,
    F: np.ndarray,
    uv_corners: np.ndarray | None = None,
    *,
    morph_offsets: np.ndarray | None = None,
    target_names=None,
    name: str = "kimono",
    extras: dict | None = None,
    texture_png: bytes | None = None,
    texture_cm: tuple | None = None,
    uv_alt_corners: np.ndarray | None = None,
    split: tuple | None = None,
) -> bytes:
    """A .glb of one mesh, optionally with morph targets.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm (written in metres).
    F : (m, 3) int
        Triangles, counter-clockwise seen from outside.
    uv_corners : (m, 3, 2) float, optional
        Bolt UV per face corner, cm.
    morph_offsets : (t, n, 3) float, optional
        Per-target vertex offsets from ``V``, cm.
    target_names : sequence of str, optional
        One name per target (``mesh.extras.targetNames``, read by Blender and three.js).
    name : str
        Name of the mesh and its node.
    extras : dict, optional
        Written into the asset's ``extras``.
    texture_png : bytes, optional
        A PNG of one repeat of the bolt's print, embedded as the base colour
        texture and tiled (REPEAT).
    texture_cm : (float, float), optional
        ``(width, length)`` of that repeat, cm: the texture coordinates are then
        the UV in repeats, ``(u / width, -v / length)`` (glTF's t runs down the
        image, the bolt's v up); without it, metres of bolt.
    uv_alt_corners : (m, 3, 2) float, optional
        A second UV set (cm), written as ``TEXCOORD_1`` in the same unit: the
        try-on page toggles between the corrected and the uncorrected UV.
    split : (vertex, faces), optional
        :func:`split_by_uv` of UVs with the same discontinuities, computed once
        (the try-on server's corrected UVs always split like the library's): every
        corner of a glTF vertex must have the same UV.

    Returns
    -------
    bytes
        The .glb file; ``mesh.extras.template_vertex_count`` is ``n``. The same
        arrays give the same bytes.
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    if uv_corners is not None:
        both = np.asarray(uv_corners, dtype=np.float64)
        if uv_alt_corners is not None:
            both = np.concatenate([both, np.asarray(uv_alt_corners, dtype=np.float64)], axis=-1)
        if split is None:
            vertex, uv, faces = split_by_uv(F, both)
        else:
            vertex, faces = split
            corner = np.empty(len(vertex), dtype=np.int64)
            corner[np.asarray(faces).ravel()] = np.arange(faces.size)
            uv = both.reshape(faces.size, -1)[corner]
    else:
        vertex, uv, faces = np.arange(len(V)), None, F
    normals = _vertex_normals(V, F)[vertex]
    chunks, views, accessors = [], [], []

    def add(arr, *, target=None, kind="VEC3", minmax=False):
        data = np.ascontiguousarray(arr).tobytes()
        offset = sum(len(c) for c in chunks)
        chunks.append(data + b"\0" * (-len(data) % 4))
        views.append(pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        comp = pygltflib.UNSIGNED_INT if arr.dtype == np.uint32 else pygltflib.FLOAT
        acc = pygltflib.Accessor(
            bufferView=len(views) - 1,
            componentType=comp,
            count=int(len(arr) if kind != "SCALAR" else arr.size),
            type=kind,
        )
        if minmax:
            acc.min = [float(x) for x in arr.min(axis=0)]
            acc.max = [float(x) for x in arr.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    position = add((V[vertex] * M_PER_CM).astype(np.float32), target=pygltflib.ARRAY_BUFFER, minmax=True)
    normal = add(normals.astype(np.float32), target=pygltflib.ARRAY_BUFFER)
    attributes = pygltflib.Attributes(POSITION=position, NORMAL=normal)
    if uv is not None:

        def texcoord(uv_cm):
            if texture_cm is None:
                return (uv_cm * M_PER_CM).astype(np.float32)
            return np.column_stack([uv_cm[:, 0] / texture_cm[0], -uv_cm[:, 1] / texture_cm[1]]).astype(
                np.float32
            )

        attributes.TEXCOORD_0 = add(texcoord(uv[:, :2]), target=pygltflib.ARRAY_BUFFER, kind="VEC2")
        if uv.shape[1] == 4:
            attributes.TEXCOORD_1 = add(texcoord(uv[:, 2:]), target=pygltflib.ARRAY_BUFFER, kind="VEC2")
    targets = []
    if morph_offsets is not None:
        for d in np.asarray(morph_offsets, dtype=np.float64):
            targets.append(
                pygltflib.Attributes(POSITION=add((d[vertex] * M_PER_CM).astype(np.float32), minmax=True))
            )
    indices = add(faces.astype(np.uint32).ravel(), target=pygltflib.ELEMENT_ARRAY_BUFFER, kind="SCALAR")
    mesh_extras = {"template_vertex_count": int(len(V))}
    if targets:
        mesh_extras["targetNames"] = [str(t) for t in target_names]
    mesh = pygltflib.Mesh(
        name=name,
        primitives=[pygltflib.Primitive(attributes=attributes, indices=indices, material=0, targets=targets)],
        weights=[0.0] * len(targets) if targets else None,
        extras=mesh_extras,
    )
    material = pygltflib.Material(
        name="cloth",
        doubleSided=True,  # single-layer cloth: its inside shows at the openings
        pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
            baseColorFactor=[0.8, 0.8, 0.8, 1.0], metallicFactor=0.0, roughnessFactor=0.9
        ),
    )
    images, textures, samplers = [], [], []
    if texture_png is not None:
        offset = sum(len(c) for c in chunks)
        chunks.append(texture_png + b"\0" * (-len(texture_png) % 4))
        views.append(pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=len(texture_png)))
        images.append(pygltflib.Image(bufferView=len(views) - 1, mimeType="image/png"))
        samplers.append(
            pygltflib.Sampler(magFilter=pygltflib.LINEAR, minFilter=pygltflib.LINEAR_MIPMAP_LINEAR)
        )
        textures.append(pygltflib.Texture(sampler=0, source=0))
        material.pbrMetallicRoughness.baseColorFactor = [1.0, 1.0, 1.0, 1.0]
        material.pbrMetallicRoughness.baseColorTexture = pygltflib.TextureInfo(index=0)
    blob = b"".join(chunks)
    gltf = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0", generator="kimono_pipeline", extras=extras or {}),
        scene=0,
        scenes=[pygltflib.Scene(nodes=[0])],
        nodes=[pygltflib.Node(mesh=0, name=name)],
        meshes=[mesh],
        materials=[material],
        images=images,
        textures=textures,
        samplers=samplers,
        accessors=accessors,
        bufferViews=views,
        buffers=[pygltflib.Buffer(byteLength=len(blob))],
    )
    gltf.extras = {}
    gltf.set_binary_blob(blob)
    return b"".join(gltf.save_to_bytes())
