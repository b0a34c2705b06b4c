"""The target-shape library: the template's parts and measuring lines, each
corresponded scan measured and checked, and the blendshapes built from them."""

from .build import build_library, load_parts, run_measure, to_garment_frame
from .edge_sets import build_edge_sets, load_edge_sets, mesh_edges
from .parts import build_parts, face_layers, seam_vertices

__all__ = [
    "build_edge_sets",
    "build_library",
    "build_parts",
    "face_layers",
    "load_edge_sets",
    "load_parts",
    "mesh_edges",
    "run_measure",
    "seam_vertices",
    "to_garment_frame",
]
