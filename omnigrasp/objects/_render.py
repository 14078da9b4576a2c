"""Contact sheets: a grid of small shaded views of objects, drawn headless with matplotlib's Agg canvas."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._asset import ObjectAsset
from ._hulls import hull_mesh


def _view_matrix(azimuth: float, elevation: float) -> np.ndarray:
    """Rows: screen x, screen y, depth (towards the viewer) for a camera at (azimuth, elevation) [rad]."""
    ca, sa, ce, se = np.cos(azimuth), np.sin(azimuth), np.cos(elevation), np.sin(elevation)
    right = np.array([-sa, ca, 0.0])
    toward = np.array([ce * ca, ce * sa, se])  # from the object to the camera
    up = np.cross(toward, right)
    return np.stack([right, up, toward])


def _triangles(asset: ObjectAsset, style: str) -> tuple[np.ndarray, np.ndarray]:
    """Triangles [T, 3, 3] and a colour index per triangle (0 for the surface, the part number for hulls)."""
    if style == "hulls":
        tris, ids = [], []
        for k, h in enumerate(asset.hulls):
            m = hull_mesh(h)
            tris.append(np.asarray(m.vertices)[np.asarray(m.faces)])
            ids.append(np.full(len(m.faces), k))
        return np.concatenate(tris), np.concatenate(ids)
    tri = np.asarray(asset.vertices, np.float64)[np.asarray(asset.faces)]
    return tri, np.zeros(len(tri), dtype=np.int64)


def render_contact_sheet(
    assets: Sequence[ObjectAsset],
    path: str | Path,
    *,
    columns: int | None = None,
    style: str = "surface",
    title: str | None = None,
    cell_inches: float = 1.5,
    dpi: int = 110,
    azimuth: float = np.deg2rad(-60.0),
    elevation: float = np.deg2rad(25.0),
) -> Path:
    """Draw every asset in a grid cell (shaded, seen from above the table) and save a PNG.

    ``style``: "surface" colours each object by family; "hulls" colours each convex part. Each cell is
    labelled with the name, the longest side [cm] and the part count. Returns the path written.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    if style not in ("surface", "hulls"):
        raise ValueError(f"style must be 'surface' or 'hulls', got {style!r}")
    if not assets:
        raise ValueError("no objects to draw")
    n = len(assets)
    cols = columns or int(np.ceil(np.sqrt(n * 1.4)))
    rows = int(np.ceil(n / cols))
    head = 0.35 if title else 0.0
    fig = Figure(figsize=(cols * cell_inches, rows * cell_inches + head), dpi=dpi)
    FigureCanvasAgg(fig)
    if title:
        fig.suptitle(title, fontsize=10)
    view = _view_matrix(azimuth, elevation)
    light = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    cmap = matplotlib.colormaps["tab20"]
    families = list(dict.fromkeys(a.family for a in assets))
    h_frac = rows * cell_inches / (rows * cell_inches + head)
    for i, asset in enumerate(assets):
        r, c = divmod(i, cols)
        ax = fig.add_axes((c / cols, h_frac * (1 - (r + 1) / rows), 1 / cols, h_frac / rows))
        ax.set_axis_off()
        tri, ids = _triangles(asset, style)
        p = tri @ view.T  # [T, 3, 3]: screen x, screen y, depth
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]) @ view.T
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        shade = 0.35 + 0.65 * np.abs(normal @ light)
        order = np.argsort(p[:, :, 2].mean(axis=1))  # far to near
        base = np.array([cmap(families.index(asset.family) % 20)[:3]] * len(ids)) if style == "surface" else \
            np.array([cmap(k % 20)[:3] for k in ids])
        colours = np.clip(base * shade[:, None], 0.0, 1.0)
        ax.add_collection(PolyCollection(p[order, :, :2], facecolors=colours[order], edgecolors="none", antialiased=False))
        lo, hi = p[:, :, :2].reshape(-1, 2).min(axis=0), p[:, :, :2].reshape(-1, 2).max(axis=0)
        half = 0.5 * float((hi - lo).max()) * 1.15
        mid = 0.5 * (lo + hi)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half * 1.25, mid[1] + half)
        ax.set_aspect("equal")
        size_cm = 100.0 * float(asset.extents.max())
        ax.text(0.5, 0.02, f"{asset.name}\n{size_cm:.1f} cm, {asset.hull_count} part{'s' if asset.hull_count > 1 else ''}",
                transform=ax.transAxes, ha="center", va="bottom", fontsize=5.5)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
