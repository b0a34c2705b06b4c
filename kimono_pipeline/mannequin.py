"""The dress form a scanner sees around the kimono: neck stub, hands, stand.

Built from the body measurements and placed from the garment's own key points
(template frame, cm). The torso itself is hidden under the kimono.
"""

from __future__ import annotations

import numpy as np
import trimesh

SKIN = (0.86, 0.76, 0.66)
STAND = (0.18, 0.18, 0.2)


def build_mannequin(body: dict, info: dict) -> list[tuple[trimesh.Trimesh, tuple]]:
    """Visible mannequin parts as ``[(mesh, rgb), ...]`` in cm, template frame.

    Parameters
    ----------
    body : dict
        Body measurements (``neck`` optional, cm).
    info : dict
        :attr:`kimono_pipeline.garment.Kimono.info` of the kimono it wears.
    """
    neck = body.get("neck") or 33.0
    r_n = neck / (2 * np.pi)
    x_s, z_s = info["side_seam_xz"]
    y_top = info["y_top"]
    parts = []
    stub = trimesh.creation.capsule(height=12.0, radius=r_n, count=[24, 12])
    stub.apply_translation([0.0, 0.0, 6.0])  # capsule along +z from its base
    R = trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0])
    stub.apply_transform(R)
    stub.apply_translation([0.0, y_top - 1.0, z_s])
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
