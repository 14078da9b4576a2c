"""Headless video of recordings through Newton's SensorCamera (CPU Warp): MP4/GIF files, framing, overlays."""

from __future__ import annotations

import math

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

from omnigrasp.export import (
    REFERENCE_COLOR,
    CameraCfg,
    Recording,
    RecordingRenderer,
    TableBox,
    camera_path,
    render_video,
)
from omnigrasp.objects import box_asset
from omnigrasp.sim import load_humanoid_spec

FRAMES = 8
W, H = 160, 120
# a fixed camera in front of the humanoid, right of the table, looking at the hands' height
FIXED = CameraCfg(eye=(2.2, -1.6, 1.5), target=(0.3, 0.0, 0.9))


def _recording(frames: int = FRAMES, away: bool = False) -> Recording:
    """A humanoid standing at the origin, raising its arms, with a 12 cm box rising above the table.

    ``away`` moves humanoid and object 50 m below the ground plane: the same camera then sees only background.
    """
    spec = load_humanoid_spec()
    s = np.linspace(0.0, 1.0, frames)[:, None]
    dof_q = np.zeros((frames, spec.dof_count))
    for side, sign in (("L", 1.0), ("R", -1.0)):
        j = spec.body_index(f"{side}_Shoulder") - 1
        dof_q[:, 3 * j + 0] = sign * 0.6 * s[:, 0]
    drop = -50.0 if away else 0.0
    root_pos = np.concatenate((np.zeros((frames, 2)), np.full((frames, 1), spec.root_height + drop)), axis=1)
    root_rot = np.tile([0.0, 0.0, 0.0, 1.0], (frames, 1))
    obj = np.concatenate(
        (0.45 + 0.0 * s, 0.0 * s, 0.82 + drop + 0.15 * s, np.tile([0.0, 0.0, 0.0, 1.0], (frames, 1))), 1
    )
    ref = obj.copy()
    ref[:, 2] += 0.1
    ref[:, 0] += 0.1 * np.sin(math.pi * s[:, 0])
    return Recording.from_joint_angles(
        spec,
        fps=30.0,
        root_pos=root_pos,
        root_rot=root_rot,
        dof_q=dof_q,
        object_pose=obj,
        reference=ref,
        asset=box_asset((0.06, 0.06, 0.06)),
        table=TableBox(center=(0.55, 0.0, 0.38), half_extents=(0.3, 0.4, 0.38)),
    )


@pytest.fixture(scope="module")
def recording():
    return _recording()


def _patch(img: np.ndarray, uv: np.ndarray, r: int = 1) -> np.ndarray:
    x, y = int(uv[0]), int(uv[1])
    return img[y - r : y + r + 1, x - r : x + r + 1].reshape(-1, 3).astype(np.float64).mean(0)


def test_mp4_frames_show_humanoid_and_object(recording, tmp_path):
    path = render_video(recording, tmp_path / "episode.mp4", width=W, height=H, camera=FIXED, progress=False)
    frames = iio.imread(path)
    assert frames.shape == (FRAMES, H, W, 3)
    assert all(f.std() > 10.0 for f in frames)  # not blank
    background = RecordingRenderer(_recording(away=True), width=W, height=H, camera=FIXED).render_frame(0)
    renderer = RecordingRenderer(recording, width=W, height=H, camera=FIXED)
    for t in (0, FRAMES - 1):
        pelvis_uv, chest_uv = renderer.project(t, recording.body_pos[t, [0, recording.body_names.index("Chest")]])[0]
        (obj_uv,), (front,) = renderer.project(t, recording.object_pose[t, None, :3])
        assert front and 2 < obj_uv[0] < W - 2 and 2 < obj_uv[1] < H - 2
        for uv in (pelvis_uv, chest_uv, obj_uv):  # the bodies cover pixels the background shows elsewhere
            diff = np.abs(_patch(frames[t], uv) - _patch(background, uv)).sum()
            assert diff > 40.0, (t, uv, diff)
        # the object is orange (R > B), the sky above it is not
        obj = _patch(frames[t], obj_uv)
        assert obj[0] - obj[2] > 60.0, obj
    corner = frames[0][:6, -6:].reshape(-1, 3).mean(0)
    np.testing.assert_allclose(corner, background[:6, -6:].reshape(-1, 3).mean(0), atol=12.0)


def test_overlay_draws_reference_path(recording):
    renderer = RecordingRenderer(recording, width=W, height=H, camera=FIXED)
    plain = renderer.render_frame(3)
    drawn = renderer.draw_overlay(3, plain, clock=False)
    uv, front = renderer.project(3, recording.reference[:, :3])
    assert front.all()
    # the polyline passes through the projected reference points (exact colour: no compression here)
    hits = sum(
        np.any(np.all(drawn[int(v) - 1 : int(v) + 2, int(u) - 1 : int(u) + 2] == REFERENCE_COLOR, axis=-1)) for u, v in uv
    )
    assert hits >= len(uv) - 1, hits
    assert (drawn != plain).any(axis=-1).sum() < 0.05 * W * H  # an overlay, not a repaint


def test_gif_fallback_by_extension(recording, tmp_path):
    short = Recording(
        **{k: getattr(recording, k) for k in ("fps", "body_names", "body_parents", "spec", "asset", "table")},
        body_pos=recording.body_pos[:4],
        body_rot=recording.body_rot[:4],
        object_pose=recording.object_pose[:4],
        reference=recording.reference[:4],
    )
    path = render_video(
        short, tmp_path / "episode.gif", width=64, height=48, shadows=False, checker_ground=False, progress=False
    )
    with Image.open(path) as gif:
        assert gif.n_frames == 4 and gif.size == (64, 48)


def test_follow_camera_frames_everything():
    rec = _recording(frames=30)
    # walk the humanoid and object 3 m along +y: the following camera must keep every body in view
    shift = np.linspace(0.0, 3.0, 30)[:, None]
    rec.body_pos[..., 1] += shift
    rec.object_pose[:, 1] += shift[:, 0]
    for cfg in (CameraCfg(), CameraCfg(follow=False), CameraCfg(azimuth_deg=90.0, elevation_deg=45.0, fov_deg=30.0)):
        eyes, rots = camera_path(rec, cfg, W / H)
        assert eyes.shape == (30, 3) and rots.shape == (30, 3, 3)
        np.testing.assert_allclose(
            np.einsum("tij,tik->tjk", rots, rots), np.broadcast_to(np.eye(3), (30, 3, 3)), atol=1e-9
        )
        pts = np.concatenate((rec.body_pos, rec.object_pose[:, None, :3]), axis=1)
        cam = np.einsum("tni,tij->tnj", pts - eyes[:, None], rots)
        depth = -cam[..., 2]
        h = math.tan(math.radians(cfg.fov_deg) / 2)
        assert (depth > 0.5).all()
        assert (np.abs(cam[..., 1] / depth) < h).all() and (np.abs(cam[..., 0] / depth) < h * W / H).all()


def test_bad_arguments(recording, tmp_path):
    with pytest.raises(ValueError, match=r"\.mp4"):
        render_video(recording, tmp_path / "episode.avi", progress=False)
    with pytest.raises(ValueError, match="even"):
        render_video(recording, tmp_path / "odd.mp4", width=65, height=48, progress=False)
    with pytest.raises(ValueError, match="both eye and target"):
        camera_path(recording, CameraCfg(eye=(1.0, 0.0, 1.0)), 4 / 3)


def test_strip_puts_the_chosen_frames_side_by_side(recording, tmp_path):
    """Four requested times of an 8-frame (0.27 s) recording clip to the frames 0, 3, 7 and 7: three distinct frames
    side by side, each the renderer's frame with its overlay."""
    from omnigrasp.export import render_strip

    path = render_strip(recording, tmp_path / "strip.png", times_s=(0.0, 0.1, 0.5, 9.0), width=W, height=H,
                        camera=FIXED)
    strip = np.asarray(Image.open(path))
    assert strip.shape == (H, 3 * W, 3)
    renderer = RecordingRenderer(recording, width=W, height=H, camera=FIXED)
    last = renderer.draw_overlay(7, renderer.render_frame(7))
    assert np.abs(strip[:, 2 * W :].astype(int) - last.astype(int)).mean() < 1.0
    with pytest.raises(ValueError, match="png"):
        render_strip(recording, tmp_path / "strip.jpg")
