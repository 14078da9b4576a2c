"""One world's episode as plain arrays (a :class:`Recording`), its ``.npz`` form, and a recorder for a Scene."""

from __future__ import annotations

import dataclasses
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..objects import ObjectAsset
from ..sim import BodySpec, GeomSpec, HumanoidSpec

if TYPE_CHECKING:
    import torch

    from ..sim import Scene

FORMAT_NAME = "omnigrasp.recording"
"""Value of the ``format`` entry of every recording file."""
FORMAT_VERSION = 1
"""Version of the recording file layout written by :meth:`Recording.save`."""

_QUAT_NORM_TOL = 1e-3


class RecordingError(ValueError):
    """A recording (in memory or on disk) is malformed; the message names the file, the entry and the fix."""


@dataclass(frozen=True, kw_only=True)
class TableBox:
    """The table of a world: an axis-aligned box."""

    center: tuple[float, float, float]
    """Box centre in the world frame [m]."""
    half_extents: tuple[float, float, float]
    """Box half-sizes [m]."""


@dataclass(kw_only=True, eq=False)
class Recording:
    """One world's episode at the policy rate: humanoid body poses, object pose, optional reference.

    Frame ``t`` is the state after policy step ``t`` (time ``t / fps``). Poses are in the world frame;
    quaternions are (x, y, z, w) as everywhere in omnigrasp. The humanoid spec and the object asset ride
    along so that exporters can rebuild the geometry without the simulator.
    """

    fps: float
    """Frames per second [Hz] (the policy rate, 30 by default)."""
    body_names: tuple[str, ...]
    """Humanoid body names, in the spec's order (parents before children)."""
    body_parents: np.ndarray
    """Parent index of each body [B] (-1 for the root)."""
    body_pos: np.ndarray
    """Body origins [T, B, 3] in the world frame [m]."""
    body_rot: np.ndarray
    """Body rotations [T, B, 4] (xyzw)."""
    object_pose: np.ndarray
    """Object body pose [T, 7]: position [m] and xyzw rotation of the asset's canonical frame."""
    spec: HumanoidSpec
    """The humanoid whose geoms (in each body's frame) are drawn and exported."""
    asset: ObjectAsset
    """The object whose surface mesh is drawn and exported."""
    reference: np.ndarray | None = None
    """Reference (target) object trajectory [T, 7], if the task had one."""
    table: TableBox | None = None
    """The table of the world, if it was present (``center``: its pose in the first frame it was there)."""
    table_pose: np.ndarray | None = None
    """The table's pose in each frame [T, 7] (position [m], xyzw), as the episode moved it: lowered or raised by
    the reset, parked below the ground once removed (see :attr:`table_visible`). None: static at ``table.center``."""
    meta: dict[str, Any] = field(default_factory=dict)
    """Free-form JSON-serialisable provenance (checkpoint, world index, success, ...)."""

    def __post_init__(self) -> None:
        self.body_names = tuple(str(n) for n in self.body_names)
        self.body_parents = np.asarray(self.body_parents, dtype=np.int64)
        self.body_pos = np.asarray(self.body_pos, dtype=np.float32)
        self.body_rot = np.asarray(self.body_rot, dtype=np.float32)
        self.object_pose = np.asarray(self.object_pose, dtype=np.float32)
        if self.reference is not None:
            self.reference = np.asarray(self.reference, dtype=np.float32)
        if self.table_pose is not None:
            self.table_pose = np.asarray(self.table_pose, dtype=np.float32)
        self.validate()

    # ---- shape --------------------------------------------------------------------------------
    @property
    def frame_count(self) -> int:
        """Number of frames T."""
        return int(self.body_pos.shape[0])

    @property
    def body_count(self) -> int:
        return len(self.body_names)

    @property
    def duration(self) -> float:
        """Length of the episode [s] (first to last frame)."""
        return (self.frame_count - 1) / self.fps

    @property
    def table_visible(self) -> np.ndarray:
        """Whether the table is there in each frame [T] bool: its top above the ground (a removed table is parked
        below it). All False without a table, all True for a static one."""
        t = self.frame_count
        if self.table is None:
            return np.zeros(t, dtype=bool)
        if self.table_pose is None:
            return np.ones(t, dtype=bool)
        return self.table_pose[:, 2] + self.table.half_extents[2] > 0.0

    def validate(self, where: str = "recording") -> None:
        """Check shapes, finiteness, unit quaternions and the spec; raise :class:`RecordingError` naming ``where``."""
        b = len(self.body_names)
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise RecordingError(f"{where}: fps must be a positive number, got {self.fps}")
        if b == 0:
            raise RecordingError(f"{where}: no bodies; body_names is empty")
        if len(set(self.body_names)) != b:
            raise RecordingError(f"{where}: body_names are not unique: {list(self.body_names)}")
        if self.body_pos.ndim != 3 or self.body_pos.shape[1:] != (b, 3) or self.body_pos.shape[0] < 1:
            raise RecordingError(
                f"{where}: body_pos has shape {self.body_pos.shape}, expected (T >= 1, {b}, 3) for {b} bodies"
            )
        t = self.body_pos.shape[0]
        expected = {"body_rot": (t, b, 4), "object_pose": (t, 7), "body_parents": (b,)}
        if self.reference is not None:
            expected["reference"] = (t, 7)
        if self.table_pose is not None:
            if self.table is None:
                raise RecordingError(f"{where}: table_pose is given without a table (TableBox half extents)")
            expected["table_pose"] = (t, 7)
        for name, shape in expected.items():
            got = getattr(self, name).shape
            if got != shape:
                raise RecordingError(f"{where}: {name} has shape {got}, expected {shape} (T={t} frames, {b} bodies)")
        for name in ("body_pos", "body_rot", "object_pose", "reference", "table_pose"):
            arr = getattr(self, name)
            if arr is not None and not np.all(np.isfinite(arr)):
                frames = np.flatnonzero(~np.all(np.isfinite(arr.reshape(t, -1)), axis=1))
                raise RecordingError(
                    f"{where}: {name} holds non-finite values in frames {frames[:5].tolist()}; "
                    "record only finite states (a world that went non-finite was reset mid-episode)"
                )
        for name, q in (("body_rot", self.body_rot), ("object_pose", self.object_pose[:, 3:])):
            err = float(np.abs(np.linalg.norm(q, axis=-1) - 1.0).max())
            if err > _QUAT_NORM_TOL:
                raise RecordingError(
                    f"{where}: {name} quaternions are not unit length (off by up to {err:.3g}); "
                    "store normalised xyzw quaternions"
                )
        for name in ("reference", "table_pose"):
            arr = getattr(self, name)
            if arr is None:
                continue
            err = float(np.abs(np.linalg.norm(arr[:, 3:], axis=-1) - 1.0).max())
            if err > _QUAT_NORM_TOL:
                raise RecordingError(f"{where}: {name} quaternions are not unit length (off by up to {err:.3g})")
        parents = self.body_parents
        if parents[0] != -1 or np.any(parents[1:] < 0) or np.any(parents[1:] >= np.arange(1, b)):
            raise RecordingError(
                f"{where}: body_parents {parents.tolist()} must start with -1 (the root) and list every parent "
                "before its child"
            )
        if self.spec.body_names != list(self.body_names):
            raise RecordingError(
                f"{where}: body_names do not match the humanoid spec {self.spec.name!r} "
                f"({self.spec.body_count} bodies); record with the spec the scene was built from"
            )
        if not np.array_equal(self.spec.parent_indices(), parents):
            raise RecordingError(f"{where}: body_parents do not match the humanoid spec {self.spec.name!r}")
        if len(self.asset.vertices) == 0 or len(self.asset.faces) == 0:
            raise RecordingError(f"{where}: object asset {self.asset.name!r} has no surface mesh (vertices/faces)")
        faces = np.asarray(self.asset.faces)
        if faces.ndim != 2 or faces.shape[1] != 3 or faces.min() < 0 or faces.max() >= len(self.asset.vertices):
            raise RecordingError(
                f"{where}: object asset {self.asset.name!r} faces must be [F, 3] indices into its "
                f"{len(self.asset.vertices)} vertices"
            )

    @classmethod
    def from_joint_angles(
        cls,
        spec: HumanoidSpec,
        *,
        fps: float,
        root_pos: np.ndarray,
        root_rot: np.ndarray,
        dof_q: np.ndarray,
        object_pose: np.ndarray,
        asset: ObjectAsset,
        reference: np.ndarray | None = None,
        table: TableBox | None = None,
        meta: dict | None = None,
    ) -> Recording:
        """A recording of a kinematic motion (no simulator): body poses by forward kinematics of hinge angles.

        Args:
            spec: the humanoid.
            fps: frame rate [Hz].
            root_pos: pelvis positions [T, 3] [m].
            root_rot: pelvis rotations [T, 4] (xyzw).
            dof_q: hinge angles [T, 3·(B−1)] [rad], in the simulator's joint order.
            object_pose: object poses [T, 7].
            asset, reference, table, meta: as in :class:`Recording`.
        """
        import torch

        from ..sim import HumanoidKinematics

        kin = HumanoidKinematics(spec)
        kin.offsets = kin.offsets.double()
        pos, rot = kin.forward(
            torch.as_tensor(np.asarray(root_pos), dtype=torch.float64),
            torch.as_tensor(np.asarray(root_rot), dtype=torch.float64),
            torch.as_tensor(np.asarray(dof_q), dtype=torch.float64),
        )
        return cls(
            fps=fps,
            body_names=tuple(spec.body_names),
            body_parents=spec.parent_indices(),
            body_pos=pos.numpy(),
            body_rot=_normalise(rot.numpy()),
            object_pose=object_pose,
            spec=spec,
            asset=asset,
            reference=reference,
            table=table,
            meta=dict(meta or {}),
        )

    # ---- file form ----------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the recording to ``path`` (``.npz``, compressed). Returns the path written."""
        path = Path(path)
        if path.suffix != ".npz":
            raise RecordingError(f"{path}: recordings are saved as .npz; pass a path ending in .npz")
        hull_sizes = np.array([len(h) for h in self.asset.hulls], dtype=np.int64)
        hulls = (
            np.concatenate([np.asarray(h, np.float32) for h in self.asset.hulls], axis=0)
            if self.asset.hulls
            else np.zeros((0, 3), np.float32)
        )
        arrays: dict[str, np.ndarray] = {
            "format": np.array(FORMAT_NAME),
            "version": np.array(FORMAT_VERSION, dtype=np.int64),
            "fps": np.array(self.fps, dtype=np.float64),
            "body_names": np.array(self.body_names),
            "body_parents": self.body_parents,
            "body_pos": self.body_pos,
            "body_rot": self.body_rot,
            "object_pose": self.object_pose,
            "spec_json": np.array(json.dumps(_spec_to_dict(self.spec))),
            "asset_json": np.array(
                json.dumps(
                    {
                        "name": self.asset.name,
                        "family": self.asset.family,
                        "density": self.asset.density,
                        "friction": self.asset.friction,
                        "meta": self.asset.meta,
                    },
                    default=str,
                )
            ),
            "asset_vertices": np.asarray(self.asset.vertices, np.float32),
            "asset_faces": np.asarray(self.asset.faces, np.int32),
            "asset_hulls": hulls,
            "asset_hull_sizes": hull_sizes,
            "meta_json": np.array(json.dumps(self.meta, default=str)),
        }
        if self.asset.bps is not None:
            arrays["asset_bps"] = np.asarray(self.asset.bps, np.float32)
        if self.reference is not None:
            arrays["reference"] = self.reference
        if self.table is not None:
            arrays["table_center"] = np.asarray(self.table.center, np.float64)
            arrays["table_half_extents"] = np.asarray(self.table.half_extents, np.float64)
        if self.table_pose is not None:
            arrays["table_pose"] = self.table_pose
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as f:
            np.savez_compressed(f, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        """Read a recording written by :meth:`save`; raise :class:`RecordingError` naming the file if it is malformed."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(
                f"recording {path} does not exist; write one with Recording.save() or EpisodeRecorder"
            )
        try:
            npz = np.load(path, allow_pickle=False)
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as err:
            raise RecordingError(
                f"{path}: not a readable .npz file ({err}); pass a file written by Recording.save()"
            ) from err
        with npz:
            keys = set(npz.files)
            if "format" not in keys or str(npz["format"]) != FORMAT_NAME:
                raise RecordingError(
                    f"{path}: not an omnigrasp recording (no format={FORMAT_NAME!r} entry); "
                    "pass a file written by Recording.save()"
                )
            version = int(npz["version"]) if "version" in keys else -1
            if version != FORMAT_VERSION:
                raise RecordingError(
                    f"{path}: recording format version {version}, this omnigrasp reads version {FORMAT_VERSION}; "
                    "re-record the episode with this version"
                )
            required = (
                "fps", "body_names", "body_parents", "body_pos", "body_rot", "object_pose",
                "spec_json", "asset_json", "asset_vertices", "asset_faces", "asset_hulls", "asset_hull_sizes",
            )  # fmt: skip
            missing = [k for k in required if k not in keys]
            if missing:
                raise RecordingError(
                    f"{path}: missing entries {missing}; the file is truncated or was not written by Recording.save()"
                )
            try:
                spec = _spec_from_dict(json.loads(str(npz["spec_json"])))
                info = json.loads(str(npz["asset_json"]))
                meta = json.loads(str(npz["meta_json"])) if "meta_json" in keys else {}
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
                raise RecordingError(f"{path}: the humanoid spec, asset or meta entry is malformed ({err!r})") from err
            sizes = np.asarray(npz["asset_hull_sizes"], np.int64)
            hulls_flat = np.asarray(npz["asset_hulls"], np.float32)
            if sizes.sum() != len(hulls_flat):
                raise RecordingError(
                    f"{path}: asset_hull_sizes sum to {sizes.sum()} but asset_hulls has {len(hulls_flat)} rows"
                )
            hulls = np.split(hulls_flat, np.cumsum(sizes)[:-1]) if len(sizes) else []
            asset = ObjectAsset(
                name=str(info["name"]),
                family=str(info.get("family", "custom")),
                hulls=list(hulls),
                vertices=np.asarray(npz["asset_vertices"], np.float32),
                faces=np.asarray(npz["asset_faces"], np.int32),
                density=float(info.get("density", 1000.0)),
                friction=float(info.get("friction", 1.0)),
                bps=np.asarray(npz["asset_bps"], np.float32) if "asset_bps" in keys else None,
                meta=dict(info.get("meta", {})),
            )
            table = None
            if "table_center" in keys:
                table = TableBox(
                    center=tuple(float(v) for v in npz["table_center"]),
                    half_extents=tuple(float(v) for v in npz["table_half_extents"]),
                )
            try:
                return cls(
                    fps=float(npz["fps"]),
                    body_names=tuple(str(n) for n in npz["body_names"]),
                    body_parents=npz["body_parents"],
                    body_pos=npz["body_pos"],
                    body_rot=npz["body_rot"],
                    object_pose=npz["object_pose"],
                    reference=npz["reference"] if "reference" in keys else None,
                    spec=spec,
                    asset=asset,
                    table=table,
                    table_pose=npz["table_pose"] if "table_pose" in keys else None,
                    meta=meta,
                )
            except RecordingError as err:
                raise RecordingError(str(err).replace("recording:", f"{path}:", 1)) from None


def _spec_to_dict(spec: HumanoidSpec) -> dict:
    doc = dataclasses.asdict(spec)
    doc["source"] = str(spec.source)
    return doc


def _tuples(value):
    """JSON lists back to the (nested) tuples the frozen spec dataclasses hold."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _from_fields(cls, raw: dict, **override):
    """An instance of dataclass ``cls`` from the fields of ``raw`` it declares (unknown keys are ignored, so
    files written by a newer spec load; fields missing from older files keep their defaults)."""
    kwargs = {f.name: _tuples(raw[f.name]) for f in dataclasses.fields(cls) if f.name in raw}
    kwargs.update(override)
    return cls(**kwargs)


def _spec_from_dict(doc: dict) -> HumanoidSpec:
    bodies = tuple(_from_fields(BodySpec, raw, geom=_from_fields(GeomSpec, raw["geom"])) for raw in doc["bodies"])
    return _from_fields(HumanoidSpec, doc, bodies=bodies, source=Path(doc.get("source", "")))


class EpisodeRecorder:
    """Collects one world of a :class:`~omnigrasp.sim.Scene`, one frame per policy step, into a :class:`Recording`.

    Call :meth:`record` after each ``scene.step`` (and once after the reset for the start frame), and
    :meth:`clear` when the world is reset for a new episode (auto-resets included). Frames are
    cloned on the scene's device (no host synchronisation per step) and copied to CPU numpy once, in
    :meth:`recording`. This is an export path, not part of the training step.

    Example::

        rec = EpisodeRecorder(scene, world=0)
        rec.record(reference_pose=target_pose[0])  # every frame with a reference pose, or none
        for _ in range(steps):
            scene.step(targets)
            rec.record(reference_pose=target_pose[0])
        rec.recording().save("episode.npz")
    """

    def __init__(self, scene: Scene, world: int = 0, *, max_frames: int | None = None):
        """Args:
        scene: the scene to read (its ``body_q`` torch view).
        world: index of the world to record.
        max_frames: stop appending after this many frames (None: no limit).
        """
        n = scene.cfg.num_worlds
        if not 0 <= world < n:
            raise ValueError(f"world {world} out of range for a scene of {n} worlds")
        self.scene = scene
        self.world = int(world)
        self.max_frames = max_frames
        self._bodies: list[torch.Tensor] = []
        self._references: list[torch.Tensor | None] = []
        self._table: TableBox | None = None

    def __len__(self) -> int:
        return len(self._bodies)

    def clear(self) -> None:
        """Drop the frames recorded so far (call at the start of a new episode)."""
        self._bodies.clear()
        self._references.clear()
        self._table = None

    def record(self, reference_pose: torch.Tensor | np.ndarray | None = None) -> None:
        """Append the world's current state; ``reference_pose`` [7] is the object's target pose this step."""
        import torch

        if self.max_frames is not None and len(self._bodies) >= self.max_frames:
            return
        scene = self.scene
        # humanoid bodies, then the object (body 52) and the table (body 53) of this world
        frame = scene.body_q[self.world, : scene.table_body + 1].detach().clone()
        if not self._bodies:
            # a reset moves the table by its mocap target, which body_q shows only after the next step: the start
            # frame takes the pose the first step will simulate it at; later frames, body_q's (the step's own)
            frame[scene.table_body] = scene.table_pose[self.world]
        self._bodies.append(frame)
        if reference_pose is not None:
            ref = torch.as_tensor(reference_pose, dtype=torch.float32).detach().reshape(-1)
            ref = ref.to(scene.torch_device, copy=True)
            if ref.shape != (7,):
                raise ValueError(f"reference_pose has {ref.numel()} values, expected 7 (position, xyzw quaternion)")
            self._references.append(ref)
        else:
            self._references.append(None)

    def recording(self, meta: dict | None = None) -> Recording:
        """The frames recorded so far as a :class:`Recording` (copied to CPU numpy)."""
        import torch

        if not self._bodies:
            raise RecordingError("no frames recorded; call EpisodeRecorder.record() after each scene step")
        scene = self.scene
        q = torch.stack(self._bodies).cpu().numpy().astype(np.float32)  # [T, 54, 7]
        nb = scene.HUMANOID_BODIES
        has_ref = [r is not None for r in self._references]
        if any(has_ref) and not all(has_ref):
            raise RecordingError(
                f"reference_pose was given for {sum(has_ref)} of {len(has_ref)} frames; give it every frame or never"
            )
        reference = None
        if all(has_ref):
            reference = torch.stack(self._references).cpu().numpy().astype(np.float32)
            reference[:, 3:] = _normalise(reference[:, 3:])
        table = table_pose = None
        poses = q[:, scene.table_body].astype(np.float64)
        half = np.asarray(scene.cfg.table_half_extents, dtype=np.float64)
        present = poses[:, 2] + half[2] > 0.0  # a removed table is parked below the ground
        if present.any():
            first = int(np.argmax(present))
            table = TableBox(center=tuple(poses[first, :3].tolist()), half_extents=tuple(half.tolist()))
            table_pose = np.concatenate((poses[:, :3], _normalise(poses[:, 3:])), axis=-1)
        spec = scene.spec
        info = {"world": self.world, "num_worlds": scene.cfg.num_worlds, "device": str(scene.cfg.device)}
        info.update(meta or {})
        return Recording(
            fps=1.0 / scene.cfg.policy_dt,
            body_names=tuple(spec.body_names),
            body_parents=spec.parent_indices(),
            body_pos=q[:, :nb, 0:3],
            body_rot=_normalise(q[:, :nb, 3:7]),
            object_pose=np.concatenate(
                (q[:, scene.object_body, 0:3], _normalise(q[:, scene.object_body, 3:7])), axis=-1
            ),
            reference=reference,
            spec=spec,
            asset=scene.objects[int(scene.world_object_ids[self.world])],
            table=table,
            table_pose=table_pose,
            meta=info,
        )


def _normalise(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True).clip(min=1e-12)
