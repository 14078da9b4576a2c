"""Headless video of a :class:`Recording`: Newton's Warp ray-traced ``SensorCamera`` plus a drawn reference path.

The renderer builds its own small Newton model of one world (52 humanoid links with their capsule/box
geoms, the object's surface mesh, the table box and the ground plane; no joints, no solver) and writes the
recorded body poses into ``state.body_q`` each frame. It runs on the CPU (Warp's CPU backend) or on CUDA.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..sim import capsule_frame
from ._recording import Recording

log = logging.getLogger(__name__)

VIDEO_SUFFIXES = (".mp4", ".gif")
"""File extensions :func:`render_video` writes."""

_SKY = (0.80, 0.85, 0.91)
_GROUND = (0.55, 0.56, 0.58)
_HUMANOID = (0.80, 0.62, 0.50)
_HANDS = (0.86, 0.56, 0.44)
_OBJECT = (0.95, 0.55, 0.10)
_TABLE = (0.50, 0.36, 0.24)
REFERENCE_COLOR = (30, 200, 80)
"""RGB of the reference trajectory in rendered frames."""
_BODY_PAD = 0.15
"""Margin [m] added around body origins when framing (the geoms' extent beyond their origins)."""


@dataclass(kw_only=True)
class CameraCfg:
    """Where the video camera looks from. By default it follows the humanoid and object from the front-right."""

    azimuth_deg: float = -60.0
    """Direction from the target to the camera, about +z from +x [deg] (the humanoid faces +x; -90 is its right side)."""
    elevation_deg: float = 20.0
    """Height angle of the camera above the target [deg]."""
    fov_deg: float = 45.0
    """Vertical field of view [deg]."""
    follow: bool = True
    """Track the (smoothed) centre of humanoid and object; False keeps one camera that frames the whole episode."""
    smoothing_s: float = 1.0
    """Width of the moving average over the tracked centre [s]."""
    margin: float = 1.1
    """Extra room around the framed bodies (1 = tight)."""
    eye: tuple[float, float, float] | None = None
    """Fixed camera position [m]; with ``target`` it overrides the automatic framing."""
    target: tuple[float, float, float] | None = None
    """Fixed point the camera looks at [m]."""


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Camera-to-world rotation [3, 3] whose columns are right, up and back (the camera looks along −Z)."""
    f = target - eye
    f = f / max(float(np.linalg.norm(f)), 1e-9)
    right = np.cross(f, (0.0, 0.0, 1.0))
    if np.linalg.norm(right) < 1e-6:  # looking straight up or down
        right = np.array([1.0, 0.0, 0.0])
    right = right / np.linalg.norm(right)
    up = np.cross(right, f)
    return np.stack((right, up, -f), axis=1)


def _matrix_to_quat(m: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(m).as_quat()  # xyzw


def camera_path(recording: Recording, cfg: CameraCfg, aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera positions [T, 3] and camera-to-world rotations [T, 3, 3] framing humanoid and object."""
    t_count = recording.frame_count
    if (cfg.eye is None) != (cfg.target is None):
        raise ValueError("CameraCfg: give both eye and target for a fixed camera, or neither")
    if cfg.eye is not None:
        eye = np.asarray(cfg.eye, dtype=np.float64)
        rot = _look_at(eye, np.asarray(cfg.target, dtype=np.float64))
        return np.repeat(eye[None], t_count, 0), np.repeat(rot[None], t_count, 0)
    if not 1.0 < cfg.fov_deg < 170.0:
        raise ValueError(f"CameraCfg.fov_deg must be in (1, 170), got {cfg.fov_deg}")
    pts = np.concatenate((recording.body_pos, recording.object_pose[:, None, :3]), axis=1).astype(np.float64)
    if cfg.follow:
        lo, hi = pts.min(axis=1), pts.max(axis=1)
        centre = 0.5 * (lo + hi)  # [T, 3]
        radius = float(np.linalg.norm(pts - centre[:, None], axis=-1).max())
        w = max(1, round(cfg.smoothing_s * recording.fps))
        if w > 1 and t_count > 1:
            padded = np.pad(centre, ((w // 2, w - 1 - w // 2), (0, 0)), mode="edge")
            kernel = np.ones(w) / w
            centre = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(3)], axis=-1)
            # the smoothed centre lags: frame whatever it leaves out
            radius = float(np.linalg.norm(pts - centre[:, None], axis=-1).max())
    else:
        flat = pts.reshape(-1, 3)
        c = 0.5 * (flat.min(axis=0) + flat.max(axis=0))
        centre = np.repeat(c[None], t_count, 0)
        radius = float(np.linalg.norm(flat - c, axis=-1).max())
    radius += _BODY_PAD
    vfov = math.radians(cfg.fov_deg)
    hfov = 2.0 * math.atan(math.tan(0.5 * vfov) * aspect)
    dist = cfg.margin * radius / math.sin(0.5 * min(vfov, hfov))
    az, el = math.radians(cfg.azimuth_deg), math.radians(cfg.elevation_deg)
    direction = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    eyes = centre + dist * direction
    rots = np.stack([_look_at(e, c) for e, c in zip(eyes, centre)])
    return eyes, rots


class RecordingRenderer:
    """Renders frames of a :class:`Recording` with ``newton.sensors.SensorCamera`` (headless, CPU or CUDA).

    The first frame compiles Warp's render kernels (a few seconds on the CPU, cached on disk afterwards).
    """

    def __init__(
        self,
        recording: Recording,
        *,
        width: int = 640,
        height: int = 480,
        device: str = "cpu",
        camera: CameraCfg | None = None,
        shadows: bool = True,
        checker_ground: bool = True,
    ):
        """Args:
        recording: the episode to render.
        width, height: image size [px].
        device: Warp device of the render ("cpu", "cuda:0").
        camera: camera placement (default: follow from the front-right).
        shadows: cast shadows from the default light.
        checker_ground: texture the ground with 0.5 m checkers (shows motion under a following camera;
            about 30% of the CPU render time).
        """
        import newton
        import warp as wp
        from newton.sensors import SensorCamera

        if width < 2 or height < 2:
            raise ValueError(f"image size must be at least 2x2 px, got {width}x{height}")
        self.recording = rec = recording
        self.width, self.height = int(width), int(height)
        self.camera_cfg = camera or CameraCfg()
        self.device = wp.get_device(device)

        spec = rec.spec
        hands = set(spec.hand_bodies("L")) | set(spec.hand_bodies("R"))
        b = newton.ModelBuilder()
        for i, body in enumerate(spec.bodies):
            link = b.add_link(label=f"humanoid/{body.name}")
            g = body.geom
            color = _HANDS if i in hands else _HUMANOID
            if g.type == "capsule":
                c, q, h = capsule_frame(g)
                b.add_shape_capsule(
                    link, xform=wp.transform(wp.vec3(*c), wp.quat(*q)), radius=g.radius, half_height=h, color=color
                )
            else:
                b.add_shape_box(
                    link,
                    xform=wp.transform(wp.vec3(*g.at), wp.quat_identity()),
                    hx=g.half[0],
                    hy=g.half[1],
                    hz=g.half[2],
                    color=color,
                )
        obj = b.add_link(label="object")
        mesh = newton.Mesh(
            np.asarray(rec.asset.vertices, np.float32),
            np.asarray(rec.asset.faces, np.int32).reshape(-1),
            compute_inertia=False,
        )
        b.add_shape_mesh(obj, mesh=mesh, color=_OBJECT)
        self._table_pose = None
        if rec.table is not None:
            table = b.add_link(label="table")
            hx, hy, hz = rec.table.half_extents
            b.add_shape_box(table, hx=hx, hy=hy, hz=hz, color=_TABLE)
            self._table_pose = np.array([*rec.table.center, 0.0, 0.0, 0.0, 1.0], dtype=np.float32)
        ground = b.shape_count
        b.add_ground_plane(color=_GROUND)
        self.model = b.finalize(device=self.device)
        self.state = self.model.state()
        self._body_q = np.zeros((self.model.body_count, 7), dtype=np.float32)
        if self._table_pose is not None:
            self._body_q[-1] = self._table_pose

        self.sensor = SensorCamera(
            self.model,
            default_render_config=SensorCamera.RenderConfig(enable_shadows=shadows, enable_textures=checker_ground),
            default_clear_data=SensorCamera.ClearData(clear_color=_pack_rgba(_SKY)),
        )
        self.sensor.create_default_light(enable_shadows=shadows)
        if checker_ground:
            self.sensor.assign_checkerboard_material(shape_indices=[ground], resolution=64, checker_size=32)
        self.fov = math.radians(self.camera_cfg.fov_deg)
        self._rays = SensorCamera.compute_camera_rays_pinhole(
            self.width, self.height, camera_fov=self.fov, device=self.device
        )
        self._image = self.sensor.allocate_image_color(1, self.width, self.height)
        self._cam_xf = wp.zeros(1, dtype=wp.transformf, device=self.device)
        self._world = wp.array([0], dtype=wp.int32, device=self.device)
        self.eyes, self.rotations = camera_path(rec, self.camera_cfg, self.width / self.height)
        self._font = None
        self._cam_quats = np.stack([_matrix_to_quat(r) for r in self.rotations]).astype(np.float32)

    @property
    def frame_count(self) -> int:
        return self.recording.frame_count

    def project(self, t: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image coordinates [N, 2] (x right, y down, in pixels; pixel (i, j) spans [i, i+1) × [j, j+1)) of
        world points [N, 3] seen by frame ``t``'s camera, and whether each lies in front of the camera [N]."""
        p = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.eyes[t]) @ self.rotations[t]
        depth = -p[:, 2]
        front = depth > 1e-3
        d = np.where(front, depth, 1.0)
        h = math.tan(0.5 * self.fov)
        aspect = self.width / self.height
        u = (p[:, 0] / d) / (2.0 * h * aspect) + 0.5
        v = 0.5 - (p[:, 1] / d) / (2.0 * h)
        return np.stack((u * self.width, v * self.height), axis=-1), front

    def render_frame(self, t: int) -> np.ndarray:
        """The ray-traced image of frame ``t`` [H, W, 3] (uint8 RGB), without overlays."""
        rec = self.recording
        nb = rec.body_count
        q = self._body_q
        q[:nb, :3] = rec.body_pos[t]
        q[:nb, 3:] = rec.body_rot[t]
        q[nb] = rec.object_pose[t]
        if rec.table is not None and rec.table_pose is not None:  # a removed table is parked below the ground
            q[-1] = rec.table_pose[t]
        self.state.body_q.assign(q)
        self._cam_xf.assign(np.concatenate((self.eyes[t], self._cam_quats[t]))[None].astype(np.float32))
        self.model.bvh_refit_shapes(self.state)
        self.sensor.update(self.state, self._cam_xf, self._rays, color_image=self._image, world_indices=self._world)
        img = self._image.numpy()[0].view(np.uint8).reshape(self.height, self.width, 4)  # waits for the render
        return np.ascontiguousarray(img[..., :3])

    def draw_overlay(self, t: int, image: np.ndarray, *, reference: bool = True, clock: bool = True) -> np.ndarray:
        """``image`` with the reference path (line), the current reference position (ring) and the time drawn in."""
        from PIL import Image, ImageDraw, ImageFont

        pil = Image.fromarray(image)
        draw = ImageDraw.Draw(pil)
        rec = self.recording
        scale = max(1, round(self.height / 240))
        if reference and rec.reference is not None:
            uv, front = self.project(t, rec.reference[:, :3])
            uv = uv - 0.5  # PIL puts integer coordinates at pixel centres
            runs: list[list[tuple[float, float]]] = [[]]
            for k in range(len(uv)):
                if front[k]:
                    runs[-1].append((float(uv[k, 0]), float(uv[k, 1])))
                elif runs[-1]:
                    runs.append([])
            for run in runs:
                if len(run) > 1:
                    draw.line(run, fill=REFERENCE_COLOR, width=scale)
            if front[t]:
                x, y = uv[t]
                r = 3 * scale
                draw.ellipse((x - r, y - r, x + r, y + r), outline=REFERENCE_COLOR, width=scale)
        if clock:
            if self._font is None:
                try:  # Pillow's bundled scalable font (needs FreeType); else its fixed 11 px bitmap font
                    self._font = ImageFont.load_default(size=max(10, self.height // 30))
                except (TypeError, OSError, ImportError):
                    self._font = ImageFont.load_default()
            draw.text((4 * scale, 3 * scale), f"t = {t / rec.fps:5.2f} s", fill=(20, 20, 20), font=self._font)
        return np.asarray(pil)


def _pack_rgba(rgb: tuple[float, float, float]) -> int:
    """Opaque RGBA packed as Newton's colour images hold it, returned as the signed 32-bit integer of the same
    bits: Newton bakes the clear colour into its kernel as an int32 constant, and values above 2³¹ make the
    C++ compiler warn about the (harmless) narrowing."""
    r, g, b = (round(255 * c) for c in rgb)
    packed = r | (g << 8) | (b << 16) | (255 << 24)
    return packed - (1 << 32) if packed >= (1 << 31) else packed


class _Writer:
    """MP4 through imageio-ffmpeg (libx264, yuv420p), or GIF through Pillow."""

    def __init__(self, path: Path, fps: float, width: int, height: int):
        self.path = path
        self.fps = fps
        self._frames = []
        self._mp4 = None
        if path.suffix.lower() == ".mp4":
            if width % 2 or height % 2:
                raise ValueError(f"{path}: MP4 (yuv420p) needs an even width and height, got {width}x{height}")
            try:
                import imageio.v2 as imageio
                import imageio_ffmpeg  # noqa: F401
            except ImportError as err:
                gif = path.with_suffix(".gif")
                log.warning("imageio-ffmpeg is unavailable (%s); writing %s instead of %s", err, gif, path)
                self.path = gif
            else:
                self._mp4 = imageio.get_writer(
                    str(path),
                    format="FFMPEG",
                    mode="I",
                    fps=fps,
                    codec="libx264",
                    pixelformat="yuv420p",
                    quality=8,
                    macro_block_size=1,
                    ffmpeg_log_level="error",
                )

    def append(self, frame: np.ndarray) -> None:
        if self._mp4 is not None:
            self._mp4.append_data(frame)
        else:
            from PIL import Image

            self._frames.append(Image.fromarray(frame).quantize(colors=255, method=Image.Quantize.MEDIANCUT))

    def close(self) -> Path:
        if self._mp4 is not None:
            self._mp4.close()
        elif self._frames:
            first, *rest = self._frames
            first.save(
                self.path,
                save_all=True,
                append_images=rest,
                duration=max(20, round(1000.0 / self.fps)),
                loop=0,
                optimize=False,
            )
        return self.path


def render_video(
    recording: Recording,
    path: str | Path,
    *,
    width: int = 640,
    height: int = 480,
    device: str = "cpu",
    camera: CameraCfg | None = None,
    frame_step: int = 1,
    draw_reference: bool = True,
    shadows: bool = True,
    checker_ground: bool = True,
    progress: bool = True,
) -> Path:
    """Render ``recording`` to an MP4 (H.264) or GIF file, without a display.

    Args:
        recording: the episode.
        path: output file, ``.mp4`` or ``.gif``. Without imageio-ffmpeg, an MP4 request falls back to a GIF
            next to it (the returned path says which).
        width, height: frame size [px] (even numbers for MP4).
        device: Warp device that ray-traces ("cpu", "cuda:0").
        camera: camera placement (default: follow humanoid and object from the front-right).
        frame_step: render every ``frame_step``-th frame (the video plays at ``fps / frame_step``).
        draw_reference: draw the reference trajectory and the current reference position.
        shadows: cast shadows (about 40% of the CPU render time).
        checker_ground: checkered ground (about 30% of the CPU render time).
        progress: show a tqdm progress bar.

    Returns:
        The path written.
    """
    from tqdm import tqdm

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"{path}: video output must end in one of {', '.join(VIDEO_SUFFIXES)}")
    if frame_step < 1:
        raise ValueError(f"frame_step must be >= 1, got {frame_step}")
    if path.suffix.lower() == ".mp4" and (width % 2 or height % 2):
        raise ValueError(f"{path}: MP4 (yuv420p) needs an even width and height, got {width}x{height}")
    renderer = RecordingRenderer(
        recording,
        width=width,
        height=height,
        device=device,
        camera=camera,
        shadows=shadows,
        checker_ground=checker_ground,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = _Writer(path, recording.fps / frame_step, width, height)
    frames = range(0, recording.frame_count, frame_step)
    start = time.perf_counter()
    try:
        for t in tqdm(frames, desc=f"render {path.name}", unit="frame", disable=not progress):
            image = renderer.render_frame(t)
            writer.append(renderer.draw_overlay(t, image, reference=draw_reference))
    finally:
        out = writer.close()
    log.info("rendered %d frames to %s in %.1f s", len(frames), out, time.perf_counter() - start)
    return out


def render_strip(
    recording: Recording,
    path: str | Path,
    *,
    times_s: tuple[float, ...] = (0.0, 1.0, 2.3, 4.0),
    width: int = 320,
    height: int = 400,
    device: str = "cpu",
    camera: CameraCfg | None = None,
) -> Path:
    """Render a few frames of ``recording`` side by side into one PNG (e.g. start, grasp, lifted, held).

    Args:
        recording: the episode.
        path: output ``.png``.
        times_s: episode times of the frames [s] (clipped to the recording; each labelled with its time).
        width, height: size of one frame [px].
        device: Warp device that ray-traces.
        camera: camera placement (default: follow from the front-right).

    Returns:
        The path written.
    """
    from PIL import Image

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"{path}: a frame strip is written as .png")
    renderer = RecordingRenderer(recording, width=width, height=height, device=device, camera=camera)
    frames = sorted({min(recording.frame_count - 1, max(0, round(t * recording.fps))) for t in times_s})
    images = [renderer.draw_overlay(t, renderer.render_frame(t)) for t in frames]
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate(images, axis=1)).save(path)
    return path
