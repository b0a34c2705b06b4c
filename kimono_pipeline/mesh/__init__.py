"""Meshes: glb export, topology and normals, as-rigid-as-possible deformation,
the template's rows, and measuring lines and stretch on a mesh."""

from .arap import ARAP, arap
from .gltf import glb_bytes, split_by_uv
from .measure import dimensions, grain_report, manifold_report, self_intersections, stretch_report
from .topology import boundary_loops, edge_chains, edge_slots, vertex_components, vertex_normals

__all__ = [
    "arap",
    "ARAP",
    "boundary_loops",
    "dimensions",
    "edge_chains",
    "edge_slots",
    "glb_bytes",
    "grain_report",
    "manifold_report",
    "self_intersections",
    "split_by_uv",
    "stretch_report",
    "vertex_components",
    "vertex_normals",
]
