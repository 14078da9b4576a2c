"""The ``procedural`` object set: seeded recipes for household-sized objects (3–25 cm), no data files.

Each family samples its parameters from ``numpy.random.default_rng([seed, family, index])`` and builds
either convex parts directly (a mug is wall segments + handle segments + a base) or, for the few
genuinely non-convex single meshes (ring, star), a closed mesh that goes through CoACD.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from . import shapes as S
from ._asset import ObjectAsset
from ._process import ProcessCfg, asset_from_mesh, asset_from_parts

PROCEDURAL_VERSION = 1
"""Bumped whenever a recipe's geometry changes (part of every cache key)."""
PROCEDURAL_SEED = 0
"""Seed of the shipped set."""
DECOMPOSE_CFG = ProcessCfg(resolution=1000, mcts_iterations=60)
"""CoACD settings of the non-convex procedural families (cheaper than the defaults; same 32 × 72 caps)."""

_Sampler = Callable[[np.random.Generator, int], tuple[str, dict]]
_Builder = Callable[[str, dict], list[np.ndarray] | tuple[np.ndarray, np.ndarray]]


@dataclass(kw_only=True, frozen=True)
class Recipe:
    """One procedural object: its family, kind and sampled parameters [m]."""

    name: str
    """Object id (``<family>_<index>``)."""
    family: str
    """Shape family."""
    kind: str
    """Variant inside the family (hammer, spatula, ...)."""
    params: dict = field(hash=False)
    """Sampled dimensions [m] and counts."""
    split: str
    """"train", "val" or "test"."""

    @property
    def decomposed(self) -> bool:
        """True when the object is a single non-convex mesh that goes through CoACD."""
        return FAMILIES[self.family].decomposed

    def geometry(self):
        """Convex parts (list of point sets) or, for decomposed families, a closed mesh (vertices, faces)."""
        return FAMILIES[self.family].build(self.kind, self.params)

    def key(self) -> str:
        """Canonical text of the recipe (with the generator version) for cache keys."""
        return json.dumps(
            {"v": PROCEDURAL_VERSION, "family": self.family, "kind": self.kind, "params": self.params}, sort_keys=True
        )

    def build(self) -> ObjectAsset:
        """The object in its canonical frame (no shape code yet)."""
        meta = {"recipe": {"family": self.family, "kind": self.kind, "params": self.params}, "kind": self.kind}
        geom = self.geometry()
        if self.decomposed:
            import trimesh

            verts, faces = geom
            mesh = trimesh.Trimesh(verts, faces, process=True)
            return asset_from_mesh(mesh, name=self.name, family=self.family, cfg=DECOMPOSE_CFG, source=self.name, meta=meta)
        return asset_from_parts(geom, name=self.name, family=self.family, meta=meta)

    def extents(self) -> np.ndarray:
        """Axis-aligned size [3] [m], from the raw geometry (no processing)."""
        geom = self.geometry()
        pts = geom[0] if self.decomposed else np.concatenate(geom)
        return pts.max(axis=0) - pts.min(axis=0)

    def part_count(self) -> int | None:
        """Convex parts, known without processing for convex-by-construction families (else None)."""
        return None if self.decomposed else len(self.geometry())


@dataclass(frozen=True)
class _Family:
    sample: _Sampler
    build: _Builder
    count: int
    decomposed: bool = False


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A uniform sample rounded to 0.1 mm (readable parameters, exact JSON)."""
    return round(float(rng.uniform(lo, hi)), 4)


# --------------------------------------------------------------------------------------------------
# primitives
def _sample_box(rng, i):
    return "box", {"size": [_u(rng, 0.03, 0.2) for _ in range(3)]}


def _build_box(kind, p):
    return [S.box(p["size"])]


def _sample_cylinder(rng, i):
    return "cylinder", {"radius": _u(rng, 0.015, 0.06), "height": _u(rng, 0.03, 0.22)}


def _build_cylinder(kind, p):
    return [S.revolve([(p["radius"], 0.0), (p["radius"], p["height"])], 24)]


def _sample_sphere(rng, i):
    return "sphere", {"radius": _u(rng, 0.015, 0.06)}


def _build_sphere(kind, p):
    r = p["radius"]
    return [S.latlong((r, r, r), 7, 10)]


def _sample_capsule(rng, i):
    r = _u(rng, 0.012, 0.035)
    return "capsule", {"radius": r, "length": _u(rng, 0.02, min(0.15, 0.25 - 2 * r))}


def _build_capsule(kind, p):
    return [S.capsule_x(p["radius"], p["length"])]


def _sample_ellipsoid(rng, i):
    a = _u(rng, 0.025, 0.1)
    return "ellipsoid", {"radii": [a, _u(rng, 0.015, a), _u(rng, 0.015, min(0.06, a))]}


def _build_ellipsoid(kind, p):
    return [S.latlong(p["radii"], 7, 10)]


def _sample_cone(rng, i):
    kind = "pyramid" if i % 3 == 2 else "frustum"
    rb = _u(rng, 0.02, 0.06)
    return kind, {"bottom_radius": rb, "top_radius": round(rb * float(rng.uniform(0.1, 0.7)), 4), "height": _u(rng, 0.04, 0.2)}


def _build_cone(kind, p):
    segments, phase = (4, np.pi / 4) if kind == "pyramid" else (24, 0.0)
    return [S.revolve([(p["bottom_radius"], 0.0), (p["top_radius"], p["height"])], segments, phase)]


# --------------------------------------------------------------------------------------------------
# vessels
def _sample_mug(rng, i):
    h = _u(rng, 0.07, 0.12)
    return "mug", {
        "radius": _u(rng, 0.03, 0.05),
        "height": h,
        "wall": _u(rng, 0.004, 0.006),
        "handle_radius": _u(rng, 0.02, 0.35 * h),
        "handle_thickness": _u(rng, 0.008, 0.012),
        "handle_width": _u(rng, 0.012, 0.018),
    }


def _build_mug(kind, p, walls: int = 12, handle_segments: int = 6):
    r, h, t = p["radius"], p["height"], p["wall"]
    parts = []
    for k in range(walls):
        th0, th1 = 2 * np.pi * k / walls, 2 * np.pi * (k + 1) / walls
        parts.append(S.annular_sector((r - t, 0.0), (r, 0.0), (r - t, h), (r, h), th0, th1))
    parts.append(S.revolve([(r - t / 2, 0.0), (r - t / 2, 0.006)], 24))  # base
    a, cx, cz = p["handle_radius"], r - t / 2, h / 2
    phis = np.linspace(-np.pi / 2, np.pi / 2, handle_segments + 1)
    secs = [
        S.swept_rect(np.array([cx + a * np.cos(f), 0.0, cz + a * np.sin(f)]), np.array([np.cos(f), 0.0, np.sin(f)]),
                     p["handle_thickness"] / 2, p["handle_width"] / 2)
        for f in phis
    ]
    parts += [np.concatenate([secs[m], secs[m + 1]]) for m in range(handle_segments)]
    return parts


def _sample_bowl(rng, i):
    r = _u(rng, 0.05, 0.1)
    return "bowl", {"radius": r, "height": _u(rng, 0.035, 0.07), "base_radius": round(r * float(rng.uniform(0.45, 0.6)), 4), "wall": 0.005}


def _build_bowl(kind, p, sectors: int = 12, bands: int = 2):
    r, h, rb, t = p["radius"], p["height"], p["base_radius"], p["wall"]
    us = np.linspace(0.0, 1.0, bands + 1)
    outer = [(rb + (r - rb) * np.sin(u * np.pi / 2), h * (1 - np.cos(u * np.pi / 2))) for u in us]
    inner = []
    for u, (ro, zo) in zip(us, outer):
        dr, dz = (r - rb) * np.cos(u * np.pi / 2), h * np.sin(u * np.pi / 2)  # profile tangent
        n = np.array([-dz, dr]) / np.hypot(dr, dz)  # inward normal (up at the bottom, inward at the rim)
        inner.append((ro + t * n[0], zo + t * n[1]))
    inner[-1] = (r - t, h)  # a flat rim
    parts = []
    for k in range(sectors):
        th0, th1 = 2 * np.pi * k / sectors, 2 * np.pi * (k + 1) / sectors
        for b in range(bands):
            parts.append(S.annular_sector(inner[b], outer[b], inner[b + 1], outer[b + 1], th0, th1))
    parts.append(S.revolve([(rb + 0.002, 0.0), (rb + 0.002, t)], 24))  # base
    return parts


def _sample_bottle(rng, i):
    rb = _u(rng, 0.02, 0.042)
    if i % 4 == 3:  # a jar: wide neck, short shoulder
        rn = round(rb * float(rng.uniform(0.7, 0.85)), 4)
        return "jar", {"radius": rb, "body_height": _u(rng, 0.06, 0.12), "shoulder": _u(rng, 0.008, 0.015),
                       "neck_radius": rn, "neck_height": _u(rng, 0.01, 0.02), "cap_height": 0.015}
    return "bottle", {"radius": rb, "body_height": _u(rng, 0.08, 0.15), "shoulder": _u(rng, 0.02, 0.04),
                      "neck_radius": round(min(0.5 * rb, float(rng.uniform(0.009, 0.014))), 4),
                      "neck_height": _u(rng, 0.02, 0.035), "cap_height": 0.012}


def _build_bottle(kind, p, segments: int = 16):
    rb, hb, hs, rn, hn, hc = (p[k] for k in ("radius", "body_height", "shoulder", "neck_radius", "neck_height", "cap_height"))
    ch = 0.003  # bottom chamfer
    top = hb + hs
    body = S.revolve([(rb - ch, 0.0), (rb, ch), (rb, hb), (rn, top)], segments)
    neck = S.revolve([(rn, top - 0.003), (rn, top + hn)], segments)
    cap = S.revolve([(rn + 0.002, top + hn - 0.004), (rn + 0.002, top + hn + hc)], segments)
    return [body, neck, cap]


# --------------------------------------------------------------------------------------------------
# tools and flat shapes (all parts share the bottom plane z = 0: they lie flat on a table)
_TOOLS = ("hammer", "spatula", "screwdriver", "wrench")


def _sample_tool(rng, i):
    kind = _TOOLS[i % len(_TOOLS)]
    if kind == "hammer":
        return kind, {"length": _u(rng, 0.14, 0.2), "handle_radius": _u(rng, 0.010, 0.014),
                      "head": [_u(rng, 0.025, 0.035), _u(rng, 0.07, 0.1), _u(rng, 0.022, 0.03)]}
    if kind == "spatula":
        return kind, {"handle": [_u(rng, 0.1, 0.14), _u(rng, 0.015, 0.02), _u(rng, 0.012, 0.016)],
                      "blade": [_u(rng, 0.06, 0.07), _u(rng, 0.05, 0.07), _u(rng, 0.006, 0.008)]}
    if kind == "screwdriver":
        return kind, {"handle_radius": _u(rng, 0.012, 0.016), "handle_length": _u(rng, 0.08, 0.11),
                      "shaft_radius": _u(rng, 0.004, 0.005), "shaft_length": _u(rng, 0.06, 0.1)}
    return kind, {"length": _u(rng, 0.12, 0.18), "width": _u(rng, 0.012, 0.016), "thickness": _u(rng, 0.006, 0.009),
                  "end": _u(rng, 0.025, 0.035)}


def _build_tool(kind, p):
    g = S.on_ground
    if kind == "hammer":
        hx, hy, hz = p["head"]
        length = p["length"]
        return [g(S.prism_x(p["handle_radius"], 0.0, length - hx / 2, 8)), g(S.box((hx, hy, hz), (length - hx / 2, 0, 0)))]
    if kind == "spatula":
        (lx, ly, lz), (bx, by, bz) = p["handle"], p["blade"]
        return [g(S.box((lx, ly, lz), (lx / 2, 0, 0))), g(S.box((bx, by, bz), (lx - 0.01 + bx / 2, 0, 0)))]
    if kind == "screwdriver":
        lh = p["handle_length"]
        return [g(S.prism_x(p["handle_radius"], 0.0, lh, 10)), g(S.prism_x(p["shaft_radius"], lh - 0.005, lh + p["shaft_length"], 6))]
    length, w, t, e = p["length"], p["width"], p["thickness"], p["end"]
    return [g(S.box((length, w, t), (length / 2, 0, 0))), g(S.box((e, e, t), (0, 0, 0))), g(S.box((e, e, t), (length, 0, 0)))]


_LT = ("L", "T", "U")


def _sample_lt(rng, i):
    return _LT[i % 3], {"a": _u(rng, 0.06, 0.2), "b": _u(rng, 0.05, 0.15), "width": _u(rng, 0.02, 0.04), "thickness": _u(rng, 0.02, 0.05)}


def _build_lt(kind, p):
    a, b, w, h = p["a"], p["b"], p["width"], p["thickness"]
    if kind == "L":
        return [S.box((a, w, h), (a / 2, w / 2, h / 2)), S.box((w, b, h), (w / 2, b / 2, h / 2))]
    if kind == "T":
        return [S.box((a, w, h), (0, 0, h / 2)), S.box((w, b, h), (0, -b / 2, h / 2))]
    arm = (a - w) / 2
    return [S.box((a, w, h), (0, 0, h / 2)), S.box((w, b, h), (-arm, b / 2, h / 2)), S.box((w, b, h), (arm, b / 2, h / 2))]


# --------------------------------------------------------------------------------------------------
# composites
_COMPOSITES = ("dumbbell", "stack", "stool", "knob")


def _sample_composite(rng, i):
    kind = _COMPOSITES[i % len(_COMPOSITES)]
    if kind == "dumbbell":
        return kind, {"disc_radius": _u(rng, 0.025, 0.04), "disc_thickness": _u(rng, 0.015, 0.025),
                      "bar_radius": _u(rng, 0.008, 0.012), "bar_length": _u(rng, 0.06, 0.14)}
    if kind == "stack":
        s = _u(rng, 0.05, 0.09)
        r = round(s * float(rng.uniform(0.3, 0.45)), 4)
        return kind, {"base": [s, round(s * float(rng.uniform(0.7, 1.0)), 4), _u(rng, 0.02, 0.04)], "radius": r,
                      "height": _u(rng, 0.03, 0.07), "ball_radius": round(r * float(rng.uniform(0.6, 1.0)), 4)}
    if kind == "stool":
        return kind, {"radius": _u(rng, 0.03, 0.05), "seat": _u(rng, 0.01, 0.015), "legs": int(rng.integers(3, 5)),
                      "leg_height": _u(rng, 0.03, 0.06)}
    return kind, {"base_radius": _u(rng, 0.03, 0.05), "base_height": _u(rng, 0.01, 0.02), "stem_radius": _u(rng, 0.008, 0.015),
                  "stem_height": _u(rng, 0.03, 0.07), "top_radius": _u(rng, 0.015, 0.03)}


def _build_composite(kind, p):
    if kind == "dumbbell":
        r, d, rb, lb = p["disc_radius"], p["disc_thickness"], p["bar_radius"], p["bar_length"]
        cz = r * np.cos(np.pi / 16)  # disc axis height when a face of the 16-gon lies on the table
        left = S.prism_x(r, -lb / 2 - d, -lb / 2, 16, (0.0, cz))
        right = S.prism_x(r, lb / 2, lb / 2 + d, 16, (0.0, cz))
        bar = S.prism_x(rb, -lb / 2 - 0.002, lb / 2 + 0.002, 8, (0.0, cz))
        return [left, right, bar]
    if kind == "stack":
        (sx, sy, sz), r, h, rs = p["base"], p["radius"], p["height"], p["ball_radius"]
        ball = S.latlong((rs, rs, rs), 7, 10)
        ball[:, 2] += sz + h - 0.002 - ball[:, 2].min()
        return [S.box((sx, sy, sz), (0, 0, sz / 2)), S.revolve([(r, sz - 0.002), (r, sz + h)], 24), ball]
    if kind == "stool":
        r, ts, n, lh = p["radius"], p["seat"], p["legs"], p["leg_height"]
        parts = [S.revolve([(r, lh), (r, lh + ts)], 24)]
        for k in range(n):
            ang = 2 * np.pi * k / n
            parts.append(S.box((0.01, 0.01, lh + 0.002), (0.7 * r * np.cos(ang), 0.7 * r * np.sin(ang), (lh + 0.002) / 2)))
        return parts
    r1, h1, r2, h2, r3 = (p[k] for k in ("base_radius", "base_height", "stem_radius", "stem_height", "top_radius"))
    top = S.latlong((r3, r3, r3), 7, 10)
    top[:, 2] += h1 + h2 - 0.003 - top[:, 2].min()
    return [S.revolve([(r1, 0.0), (r1, h1)], 24), S.revolve([(r2, h1 - 0.002), (r2, h1 + h2)], 16), top]


# --------------------------------------------------------------------------------------------------
# genuinely non-convex single meshes: decomposed by CoACD
def _sample_ring(rng, i):
    major = _u(rng, 0.03, 0.07)
    return "torus", {"major": major, "minor": _u(rng, 0.008, min(0.018, 0.4 * major))}


def _build_ring(kind, p):
    return S.torus(p["major"], p["minor"])


def _sample_star(rng, i):
    outer = _u(rng, 0.03, 0.08)
    return "star", {"points": int(rng.integers(5, 8)), "outer": outer, "inner": round(outer * float(rng.uniform(0.4, 0.6)), 4),
                    "height": _u(rng, 0.015, 0.04)}


def _build_star(kind, p):
    return S.star_prism(p["points"], p["outer"], p["inner"], p["height"])


FAMILIES: dict[str, _Family] = {
    "box": _Family(_sample_box, _build_box, 24),
    "cylinder": _Family(_sample_cylinder, _build_cylinder, 24),
    "sphere": _Family(_sample_sphere, _build_sphere, 24),
    "capsule": _Family(_sample_capsule, _build_capsule, 24),
    "ellipsoid": _Family(_sample_ellipsoid, _build_ellipsoid, 24),
    "cone": _Family(_sample_cone, _build_cone, 24),
    "mug": _Family(_sample_mug, _build_mug, 24),
    "bowl": _Family(_sample_bowl, _build_bowl, 24),
    "bottle": _Family(_sample_bottle, _build_bottle, 24),
    "tool": _Family(_sample_tool, _build_tool, 24),
    "lt_shape": _Family(_sample_lt, _build_lt, 24),
    "composite": _Family(_sample_composite, _build_composite, 24),
    "ring": _Family(_sample_ring, _build_ring, 12, decomposed=True),
    "star": _Family(_sample_star, _build_star, 12, decomposed=True),
}
"""Families of the procedural set: sampler, builder, object count, whether CoACD decomposes them."""

SPLIT_FRACTIONS = {"val": 0.1, "test": 0.1}
"""Share of each family held out for validation and test (the rest trains)."""


def procedural_recipes(seed: int = PROCEDURAL_SEED) -> list[Recipe]:
    """Every recipe of the procedural set, in a fixed order (family by family), with its fixed split."""
    recipes = []
    for fam_index, (family, fam) in enumerate(FAMILIES.items()):
        splits = family_splits(fam.count, np.random.default_rng([seed, fam_index, 7919]))
        for i in range(fam.count):
            kind, params = fam.sample(np.random.default_rng([seed, fam_index, i]), i)
            recipes.append(Recipe(name=f"{family}_{i:03d}", family=family, kind=kind, params=params, split=splits[i]))
    return recipes


def family_splits(count: int, rng: np.random.Generator, *, val: float = SPLIT_FRACTIONS["val"], test: float = SPLIT_FRACTIONS["test"]) -> list[str]:
    """A split label per item: round(test·n) to test and round(val·n) to val by a seeded permutation, the
    rest train (everything trains when count < 3)."""
    if count < 3:
        return ["train"] * count
    order = rng.permutation(count)
    n_test, n_val = round(test * count), round(val * count)
    labels = ["train"] * count
    for k in order[:n_test]:
        labels[k] = "test"
    for k in order[n_test : n_test + n_val]:
        labels[k] = "val"
    return labels
