"""Motions out of the simulator: episode recordings, USD export for animation tools, and headless video.

- :class:`Recording` — one world's episode (body poses, object pose, reference, geometry); ``.npz`` on disk.
- :class:`EpisodeRecorder` — appends a :class:`~omnigrasp.sim.Scene` world's state every policy step.
- :func:`write_usd` — the episode as a USD stage (time-sampled Xforms + UsdSkel skeleton).
- :func:`render_video` / :class:`RecordingRenderer` — MP4/GIF through Newton's ray-traced ``SensorCamera``;
  :func:`render_strip` — a few frames side by side as one PNG.
- :func:`plot_trajectory` — the object's path against its reference as a PNG.
"""

from ._mesh import PolyMesh, capsule_mesh, geom_mesh, signed_volume
from ._plot import plot_trajectory, trajectory_figure
from ._recording import FORMAT_VERSION, EpisodeRecorder, Recording, RecordingError, TableBox
from ._usd import USD_SUFFIXES, joint_paths, write_usd
from ._video import (
    REFERENCE_COLOR,
    VIDEO_SUFFIXES,
    CameraCfg,
    RecordingRenderer,
    camera_path,
    render_strip,
    render_video,
)

__all__ = [
    "FORMAT_VERSION",
    "REFERENCE_COLOR",
    "USD_SUFFIXES",
    "VIDEO_SUFFIXES",
    "CameraCfg",
    "EpisodeRecorder",
    "PolyMesh",
    "Recording",
    "RecordingError",
    "RecordingRenderer",
    "TableBox",
    "camera_path",
    "capsule_mesh",
    "geom_mesh",
    "joint_paths",
    "plot_trajectory",
    "render_strip",
    "render_video",
    "signed_volume",
    "trajectory_figure",
    "write_usd",
]
