"""Objects: mesh ingestion, convex decomposition, the procedural set, user sets, shape codes.

Typical use::

    from omnigrasp.objects import load_objects, bps_codes
    objects = load_objects("procedural", "train", limit=8)      # processed once, then cached
    scene = Scene(SceneCfg(num_worlds=8), objects=objects)       # one object per world
    sigma = bps_codes(scene.objects, scene.world_object_ids)     # [N, 512] torch tensor

Every object is an :class:`ObjectAsset` in its canonical frame: origin at the centre of mass, z up as
it rests on a table, collision as convex parts (at most 32 × 72 vertices by default).
"""

from ._asset import ObjectAsset, box_asset, box_faces, box_vertices
from ._bps import BPS_COUNT, bps_codes, bps_normalization, compute_bps, load_bps_basis, make_bps_basis
from ._cache import BuildReport, ObjectSource, build_objects, load_asset, objects_cache_dir, save_asset
from ._errors import MeshError, MeshWarning, ObjectSetError
from ._hulls import (
    MassProperties,
    clean_hull,
    convex_excess,
    hull_faces,
    hull_mesh,
    hulls_mass_properties,
    union_surface,
)
from ._mesh import (
    MAX_SIZE,
    MAX_VERTICES,
    MESH_SUFFIXES,
    MIN_SIZE,
    check_mesh,
    cluster_decimate,
    decimate_mesh,
    read_mesh,
)
from ._procedural import FAMILIES, Recipe, procedural_recipes
from ._process import ProcessCfg, asset_from_file, asset_from_mesh, asset_from_parts, decompose_mesh
from ._render import render_contact_sheet
from ._sets import (
    PROCEDURAL,
    SPLITS,
    add_object_set,
    check_new_object_set,
    describe_object_set,
    load_objects,
    object_set_names,
    object_sources,
    remove_object_set,
    round_robin,
)

PROCEDURAL_FAMILIES = tuple(FAMILIES)
"""Family names of the procedural set."""

__all__ = [
    "BPS_COUNT",
    "MAX_SIZE",
    "MAX_VERTICES",
    "MESH_SUFFIXES",
    "MIN_SIZE",
    "PROCEDURAL",
    "PROCEDURAL_FAMILIES",
    "SPLITS",
    "BuildReport",
    "MassProperties",
    "MeshError",
    "MeshWarning",
    "ObjectAsset",
    "ObjectSetError",
    "ObjectSource",
    "ProcessCfg",
    "Recipe",
    "add_object_set",
    "asset_from_file",
    "asset_from_mesh",
    "asset_from_parts",
    "box_asset",
    "box_faces",
    "box_vertices",
    "bps_codes",
    "bps_normalization",
    "build_objects",
    "check_mesh",
    "check_new_object_set",
    "clean_hull",
    "cluster_decimate",
    "compute_bps",
    "convex_excess",
    "decimate_mesh",
    "decompose_mesh",
    "describe_object_set",
    "hull_faces",
    "hull_mesh",
    "hulls_mass_properties",
    "load_asset",
    "load_bps_basis",
    "load_objects",
    "make_bps_basis",
    "object_set_names",
    "object_sources",
    "objects_cache_dir",
    "procedural_recipes",
    "read_mesh",
    "remove_object_set",
    "render_contact_sheet",
    "round_robin",
    "save_asset",
    "union_surface",
]
