"""A recorded episode's object path against its reference, as a PNG (demo and play write ``trajectory.png``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._recording import Recording

FLAT_SPAN = 1e-3
"""A panel whose values span less than this [m] is flat: it says so in a note instead of drawing an empty plot."""


def trajectory_figure(recording: Recording, title: str = "object vs reference"):
    """The figure of :func:`plot_trajectory` (a matplotlib ``Figure`` on the Agg backend): height z over time
    with the position error on a second axis, and the path seen from above. Every curve has a legend entry; a
    panel whose data does not move (span under :data:`FLAT_SPAN`) marks its points and says so in a note."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    obj = np.asarray(recording.object_pose, dtype=np.float64)[:, :3]
    ref = None if recording.reference is None else np.asarray(recording.reference, dtype=np.float64)[:, :3]
    t = np.arange(len(obj)) / recording.fps
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8))
    handles = a.plot(t, obj[:, 2], label="object")
    b.plot(obj[:, 0], obj[:, 1], marker="." if _flat(obj[:, :2]) else None, label="object")
    b.plot(*obj[0, :2], "o", color="tab:blue", markersize=4, label="object start")
    if ref is not None:
        handles += a.plot(t, ref[:, 2], "--", label="reference")
        b.plot(ref[:, 0], ref[:, 1], "--", marker="." if _flat(ref[:, :2]) else None, label="reference")
        a2 = a.twinx()
        handles += a2.plot(t, 1000 * np.linalg.norm(obj - ref, axis=1), color="tab:red", alpha=0.4,
                           label="position error |object − reference|")
        a2.set_ylabel("position error [mm]")
    a.set_xlabel("time [s]")
    a.set_ylabel("height z [m]")
    a.legend(handles=handles, loc="upper left", fontsize=8)
    heights = obj[:, 2:] if ref is None else np.concatenate([obj[:, 2:], ref[:, 2:]])
    if _flat(heights):
        _note(a, f"flat: the height\nstays at {heights[0, 0]:.3f} m")
    b.set_xlabel("x [m]")
    b.set_ylabel("y [m]")
    pts = obj[:, :2] if ref is None else np.concatenate([obj[:, :2], ref[:, :2]])
    centre, span = 0.5 * (pts.min(0) + pts.max(0)), max(0.3, float(np.ptp(pts, axis=0).max()) * 1.1)
    b.set_xlim(centre[0] - span / 2, centre[0] + span / 2)
    b.set_ylim(centre[1] - span / 2, centre[1] + span / 2)
    b.set_aspect("equal")
    b.legend(fontsize=8)
    if _flat(pts):
        _note(b, f"flat: no sideways motion\n(x, y stay at {pts[0, 0]:.3f}, {pts[0, 1]:.3f} m)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_trajectory(recording: Recording, path: str | Path, title: str = "object vs reference") -> Path:
    """Write :func:`trajectory_figure` of ``recording`` as a PNG at ``path``; returns the path."""
    import matplotlib.pyplot as plt

    fig = trajectory_figure(recording, title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _flat(values: np.ndarray) -> bool:
    """Whether points [T, D] stay within :data:`FLAT_SPAN` in every coordinate."""
    return float(np.ptp(values, axis=0).max()) < FLAT_SPAN


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.06, text, transform=ax.transAxes, ha="center", va="bottom", fontsize=8, color="0.3",
            bbox={"boxstyle": "round", "facecolor": "white", "edgecolor": "0.7"})
