"""Inspection pictures of pre-grasps: the object's surface and the hands' capsules and palm boxes (matplotlib Agg)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..objects import ObjectAsset
from ..sim import HumanoidSpec, load_humanoid_spec
from ._pregrasp import PreGrasp, hand_slot_bodies

_HAND_COLOURS = {"L": "#2b6cb0", "R": "#c05621"}


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _capsule_mesh(a: np.ndarray, b: np.ndarray, radius: float, sides: int = 8) -> list[np.ndarray]:
    """Quads of a capsule's cylinder and its two end caps (as flat polygons) for drawing."""
    axis = b - a
    length = np.linalg.norm(axis)
    d = axis / max(length, 1e-9)
    u = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    ang = np.linspace(0.0, 2 * np.pi, sides + 1)
    ring = [radius * (np.cos(t) * u + np.sin(t) * v) for t in ang]
    quads = [np.array([a + ring[i], a + ring[i + 1], b + ring[i + 1], b + ring[i]]) for i in range(sides)]
    quads.append(np.array([a - radius * d + r * 0.6 for r in ring[:-1]]))
    quads.append(np.array([b + radius * d + r * 0.6 for r in ring[:-1]]))
    return quads


def _box_mesh(centre: np.ndarray, rot: np.ndarray, half: np.ndarray) -> list[np.ndarray]:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    c = corners @ rot.T + centre
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [c[list(f)] for f in faces]


def hand_polygons(spec: HumanoidSpec, bodies: Sequence[int], pos: np.ndarray, rot: np.ndarray) -> list[np.ndarray]:
    """Polygons of the collision geoms of ``bodies`` at world poses ``pos`` [B, 3], ``rot`` [B, 4] (xyzw)."""
    polys = []
    for b, p, q in zip(bodies, pos, rot):
        g = spec.bodies[b].geom
        m = _quat_matrix(np.asarray(q, np.float64))
        if g.type == "capsule":
            a = p + m @ np.asarray(g.fromto[:3])
            e = p + m @ np.asarray(g.fromto[3:])
            polys += _capsule_mesh(a, e, g.radius)
        else:
            polys += _box_mesh(p + m @ np.asarray(g.at), m, np.asarray(g.half))
    return polys


def draw_scene(ax, asset: ObjectAsset, hands: list[tuple[str, list[np.ndarray]]], *, table_z: float | None = None,
               title: str = "", elev: float = 25.0, azim: float = -60.0) -> None:
    """Draw an object's surface and hand polygons on a 3D matplotlib axis, equal scaling around the scene."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tri = np.asarray(asset.vertices, np.float64)[np.asarray(asset.faces)]
    pts = [tri.reshape(-1, 3)] + [np.concatenate(polys).reshape(-1, 3) for _, polys in hands if polys]
    allp = np.concatenate(pts)
    allp = allp[np.isfinite(allp).all(1)]
    lo, hi = allp.min(0), allp.max(0)
    if table_z is not None:
        lo[2] = min(lo[2], table_z)
    # limits first, collections without autoscaling (autoscaling many 3D panels overflows in matplotlib)
    centre, half = 0.5 * (lo + hi), max(0.5 * float((hi - lo).max()), 1e-3)
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    if table_z is not None:
        ax.add_collection3d(
            Poly3DCollection([np.array([[lo[0], lo[1], table_z], [hi[0], lo[1], table_z], [hi[0], hi[1], table_z],
                                        [lo[0], hi[1], table_z]])], facecolor="#d6bc8a", alpha=0.35),
            autolim=False,
        )
    ax.add_collection3d(Poly3DCollection(tri, facecolor="#a0aec0", edgecolor="#4a5568", linewidth=0.1, alpha=0.55),
                        autolim=False)
    for side, polys in hands:
        if polys:
            ax.add_collection3d(Poly3DCollection(polys, facecolor=_HAND_COLOURS[side], edgecolor="none", alpha=0.85),
                                autolim=False)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()
    ax.set_title(title, fontsize=7)


def render_pregrasps(
    assets: Sequence[ObjectAsset],
    grasps: Sequence[Sequence[PreGrasp]],
    path: str | Path,
    *,
    per_object: int = 3,
    spec: HumanoidSpec | None = None,
    max_objects: int = 24,
) -> Path:
    """Write a PNG grid: one row per object (at most ``max_objects``), its first ``per_object`` grasps.

    Each panel shows the object (grey), the left (blue) and right (orange) hand geoms of the grasp and the
    table plane, titled with the grasp's kind, approach, score and, where validated, whether it held.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = spec or load_humanoid_spec()
    slots = hand_slot_bodies(spec)
    rows = [(a, list(g)[:per_object]) for a, g in zip(assets, grasps)][:max_objects]
    if not rows:
        raise ValueError("render_pregrasps got no objects; pass at least one object and its grasps")
    cols = max(1, max(len(g) for _, g in rows))
    fig = plt.figure(figsize=(2.4 * cols, 2.4 * len(rows)), dpi=110)
    for r, (asset, gl) in enumerate(rows):
        if not gl:
            ax = fig.add_subplot(len(rows), cols, r * cols + 1, projection="3d")
            draw_scene(ax, asset, [], table_z=-asset.rest_height, title=f"{asset.name}: no grasp")
        for c, g in enumerate(gl):
            ax = fig.add_subplot(len(rows), cols, r * cols + c + 1, projection="3d")
            hands = []
            for h, side in enumerate(("L", "R")):
                if g.hands[h]:
                    sl = [*range(15 * h, 15 * h + 15), 30 + h]
                    hands.append((side, hand_polygons(spec, [slots[i] for i in sl], g.body_pos[sl], g.body_rot[sl])))
            held = g.meta.get("held")
            tag = "" if held is None else (" held" if held else " dropped")
            title = f"{asset.name} #{c}\n{g.meta.get('kind', '?')} {g.meta.get('approach', '')} s={g.score:.2f}{tag}"
            draw_scene(ax, asset, hands, table_z=-asset.rest_height, title=title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
