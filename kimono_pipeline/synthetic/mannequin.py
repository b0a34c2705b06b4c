"""The dress form a scanner sees around the kimono: neck stub, hands, stand.

Built from the body measurements and placed from the garment's own key points
(template frame, cm). The torso itself is hidden under the kimono.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import Delaunay

from ..errors import GarmentError

#: RGB in [0, 1] of the dress form's neck and hands, and of its stand.
SKIN = (0.86, 0.76, 0.66)
STAND = (0.18, 0.18, 0.2)
#: RGB in [0, 1] of a turntable's top (a grey, not one of the dress form's colours)
TURNTABLE_COLOR = (0.55, 0.55, 0.52)
#: cm, template frame: a turntable the stand stands on (the stand's base lies on y = 0)
TURNTABLE = {"radius": 45.0, "thickness": 3.0, "top": 0.0, "spacing": 0.8}
#: cm: the neck stub's base (the centre of its lower cap) below the collar's top
NECK_DROP = 1.0
#: cm: length of the neck stub between its caps
NECK_LENGTH = 12.0
#: cm: the neck's axis in front of the side seams' depth. The virtual tailor's
#: collar sits farther back the more it is pulled back (衣紋); with the neck here
#: the shipped collar with the least 衣紋 (M_long_arm, 0.25 cm) touches the nape
#: and the others stand off it, as on a dress form.
NECK_FORWARD = 3.5
#: cm: the least gap between the neck and the garment: a collar worn with
#: hardly any 衣紋 lies against the back of the neck; it never passes through it.
NECK_GAP = 0.2
#: cm: the step and the farthest forward move :func:`neck_axis_z` tries
NECK_STEP = 0.05
NECK_MAX_FORWARD = 10.0


def neck_axis_z(V: np.ndarray, *, radius: float, y_base: float, z_start: float) -> float:
    """Where the neck stub stands: the first place from ``z_start`` forward that clears the garment.

    The stub's vertical axis (x = 0) moves forward (+z) from ``z_start`` in
    steps of :data:`NECK_STEP` until the stub clears every garment vertex by
    :data:`NECK_GAP`. The generated collar does not know the dress form: where
    its back lies inside the neck, the scan shows skin where the collar is, and
    the clean stage cuts the collar's back away.

    Parameters
    ----------
    V : (n, 3) float
        The garment's vertices, cm, template frame.
    radius : float
        The stub's radius, cm.
    y_base : float
        Height of the centre of the stub's lower cap, cm.
    z_start : float
        Where the axis stands if nothing is in the way, cm.

    Returns
    -------
    float
        z of the axis, cm.

    Raises
    ------
    GarmentError
        When no place within :data:`NECK_MAX_FORWARD` cm in front of ``z_start``
        clears the garment.
    """
    V = np.asarray(V, float)
    # distance to the axis segment: its height part does not depend on z
    dy = np.maximum(0.0, np.maximum(y_base - V[:, 1], V[:, 1] - (y_base + NECK_LENGTH)))
    near = dy < radius + NECK_GAP
    dy, x, z = dy[near], V[near, 0], V[near, 2]
    for z_axis in z_start + np.arange(0.0, NECK_MAX_FORWARD + NECK_STEP / 2, NECK_STEP):
        if np.sqrt(dy**2 + x**2 + (z - z_axis) ** 2).min(initial=np.inf) >= radius + NECK_GAP:
            return float(z_axis)
    raise GarmentError(
        f"neck_axis_z: no place for a neck of radius {radius:.2f} cm within "
        f"{NECK_MAX_FORWARD} cm in front of z = {z_start:.2f} clears the garment"
    )


def build_mannequin(
    body: dict, info: dict, V: np.ndarray | None = None
) -> list[tuple[trimesh.Trimesh, tuple]]:
    """The visible parts of the dress form a kimono is scanned on.

    Parameters
    ----------
    body : dict
        Body measurements (``neck`` optional, cm).
    info : dict
        :attr:`kimono_pipeline.synthetic.garment.Kimono.info` of the kimono it wears.
    V : (n, 3) float, optional
        The kimono's vertices (cm): the neck, :data:`NECK_FORWARD` in front of
        the side seams, moves farther forward if the collar is in its way
        (:func:`neck_axis_z`). Without them it stands there unchecked.

    Returns
    -------
    list of (trimesh.Trimesh, tuple)
        ``(mesh, rgb)`` in cm, template frame, rgb in [0, 1]: the neck stub and
        the two hands (:data:`SKIN`), the stand's pole and base (:data:`STAND`).

    Raises
    ------
    GarmentError
        When no place for the neck clears the collar.
    """
    neck = body.get("neck") or 33.0
    r_n = neck / (2 * np.pi)
    y_base = info["y_top"] - NECK_DROP
    z_neck = info["side_seam_xz"][1] + NECK_FORWARD
    if V is not None:
        z_neck = neck_axis_z(V, radius=r_n, y_base=y_base, z_start=z_neck)
    parts = []
    stub = trimesh.creation.capsule(height=NECK_LENGTH, radius=r_n, count=[24, 12])
    stub.apply_translation([0.0, 0.0, NECK_LENGTH / 2])  # capsule along +z from its base
    R = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])
    stub.apply_transform(R)
    stub.apply_translation([0.0, y_base, z_neck])
    parts.append((stub, SKIN))
    S = np.array(info["shoulder_S"])
    A = np.array(info["arm_dir"])
    Dn = np.array(info["sleeve_depth_dir"])
    for sx in (1.0, -1.0):
        hand = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        hand.apply_scale([7.5, 4.0, 2.0])
        frame = np.eye(4)
        Ax = A * [sx, 1, 1]
        Dx = Dn * [sx, 1, 1]
        frame[:3, 0] = Ax
        frame[:3, 1] = Dx
        frame[:3, 2] = np.cross(Ax, Dx) * (1 if sx > 0 else -1)
        c = S * [sx, 1, 1] + (info["sodehaba"] + 4.5) * Ax + 9.0 * Dx
        frame[:3, 3] = c
        hand.apply_transform(frame)
        parts.append((hand, SKIN))
    pole = trimesh.creation.cylinder(radius=1.6, height=55.0, sections=24)
    pole.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    pole.apply_translation([0.0, 27.5, 0.0])
    parts.append((pole, STAND))
    base = trimesh.creation.cylinder(radius=13.0, height=0.8, sections=48)
    base.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    base.apply_translation([0.0, 0.4, 0.0])
    parts.append((base, STAND))
    return parts


def turntable(noise_cm: float = 0.05, seed: int = 0):
    """A turntable's top and rim as a triangle mesh, cm, template frame (:data:`TURNTABLE`).

    Parameters
    ----------
    noise_cm : float
        Standard deviation of a noise added to every vertex, cm.
    seed : int
        Seeds the noise.

    Returns
    -------
    V : (n, 3) float
    F : (m, 3) int
    """
    r, h, top, sp = (TURNTABLE[k] for k in ("radius", "thickness", "top", "spacing"))
    rings = int(np.ceil(r / sp))
    pts = [np.zeros((1, 2))]
    for i in range(1, rings + 1):
        ri = r * i / rings
        k = max(6, int(np.ceil(2 * np.pi * ri / sp)))
        a = 2 * np.pi * (np.arange(k) + 0.5 * (i % 2)) / k
        pts.append(np.c_[ri * np.cos(a), ri * np.sin(a)])
    xz = np.concatenate(pts)
    F_top = Delaunay(xz).simplices
    V_top = np.c_[xz[:, 0], np.full(len(xz), top), xz[:, 1]]
    # the rim: a band of the outer ring's points, down to the floor
    k = len(pts[-1])
    levels = max(2, int(np.ceil(h / sp)) + 1)
    ring = pts[-1]
    V_rim = np.concatenate(
        [np.c_[ring[:, 0], np.full(k, top - h * j / (levels - 1)), ring[:, 1]] for j in range(levels)]
    )
    j = np.arange(levels - 1)[:, None] * k
    i = np.arange(k)[None, :]
    a, b = (j + i).ravel(), (j + (i + 1) % k).ravel()
    F_rim = np.concatenate([np.c_[a, b, a + k], np.c_[b, b + k, a + k]]) + len(V_top)
    V = np.concatenate([V_top, V_rim])
    F = np.concatenate([F_top, F_rim])
    V = V + np.random.default_rng(seed).normal(0.0, noise_cm, V.shape)
    return V, F
