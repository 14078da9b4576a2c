"""The humanoid description: one table of bodies, geoms, gains and limits, read from ``assets/``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .._paths import assets_dir

FINGER_NAMES = ("Index", "Middle", "Pinky", "Ring", "Thumb")
"""Finger order inside each hand, as in SMPL-X (index, middle, pinky, ring, thumb)."""


@dataclass(frozen=True, kw_only=True)
class GeomSpec:
    """One collision geom in its body's frame."""

    type: str
    """``"capsule"`` or ``"box"``."""
    radius: float = 0.0
    """Capsule radius [m]."""
    fromto: tuple[float, ...] = ()
    """Capsule segment end points (x1 y1 z1 x2 y2 z2) in the body frame [m]."""
    half: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Box half-sizes [m]."""
    at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Box centre in the body frame [m]."""

    def volume(self) -> float:
        """Solid volume [m³]."""
        if self.type == "box":
            return 8.0 * self.half[0] * self.half[1] * self.half[2]
        a, b = np.asarray(self.fromto[:3]), np.asarray(self.fromto[3:])
        length = float(np.linalg.norm(b - a))
        return math.pi * self.radius**2 * length + 4.0 / 3.0 * math.pi * self.radius**3


@dataclass(frozen=True, kw_only=True)
class BodySpec:
    """One rigid body of the humanoid and the 3-DoF hinge joint that attaches it to its parent."""

    name: str
    parent: str | None
    """Parent body name; ``None`` for the root (free joint)."""
    pos: tuple[float, float, float]
    """Body origin in the parent's frame [m] (bodies are parent-aligned in the rest pose)."""
    geom: GeomSpec
    density: float
    """Geom density [kg/m³]."""
    ref_mass: float
    """Reference mass [kg] from the table, used to check the density-derived mass."""
    kp: float = 0.0
    """PD stiffness [N·m/rad] of each of the joint's three hinges."""
    kd: float = 0.0
    """PD damping [N·m·s/rad] of each hinge."""
    range_deg: tuple[tuple[float, float], ...] = ()
    """Hinge limits per axis x, y, z [deg]."""

    @property
    def mass(self) -> float:
        """Mass from density and geom volume [kg]."""
        return self.density * self.geom.volume()

    @property
    def range_rad(self) -> np.ndarray:
        """Hinge limits [3, 2] in radians."""
        return np.deg2rad(np.asarray(self.range_deg, dtype=np.float64))


@dataclass(frozen=True, kw_only=True)
class HumanoidSpec:
    """The whole humanoid: bodies in depth-first order (root first) and global joint settings."""

    name: str
    bodies: tuple[BodySpec, ...]
    root_height: float
    """Pelvis height above the floor in the standing start pose [m]."""
    armature: float
    """Armature of every hinge [kg·m²]."""
    friction: float
    """Sliding friction coefficient of every humanoid geom."""
    effort_limit: float | None = None
    """Torque limit of every hinge's PD actuator [N·m]: MuJoCo clamps the actuator's P + D torque on the joint
    to ±effort_limit (``actuatorfrcrange``). None: unlimited."""
    self_collision_exclude: tuple[tuple[str, str], ...]
    """The reference table's body pairs that never collide, besides each body with its parent."""
    self_collision_groups: tuple[tuple[str, ...], ...] = ()
    """Groups of bodies that never collide with each other (they cover ``self_collision_exclude``)."""
    source: Path = field(default=Path())

    # ---- counts ---------------------------------------------------------------------------
    @property
    def body_count(self) -> int:
        return len(self.bodies)

    @property
    def joint_count(self) -> int:
        """Actuated 3-DoF joints (every body but the root)."""
        return len(self.bodies) - 1

    @property
    def dof_count(self) -> int:
        """Actuated hinge DoF (3 per joint)."""
        return 3 * self.joint_count

    @property
    def body_names(self) -> list[str]:
        return [b.name for b in self.bodies]

    @property
    def total_mass(self) -> float:
        return float(sum(b.mass for b in self.bodies))

    def body_index(self, name: str) -> int:
        try:
            return self.body_names.index(name)
        except ValueError:
            raise KeyError(f"no body named {name!r} in humanoid {self.name!r}; bodies are {self.body_names}") from None

    def parent_indices(self) -> np.ndarray:
        """Parent body index per body (-1 for the root)."""
        names = self.body_names
        return np.array([-1 if b.parent is None else names.index(b.parent) for b in self.bodies], dtype=np.int64)

    # ---- named index groups ------------------------------------------------------------------
    def hand_bodies(self, side: str) -> list[int]:
        """The 15 finger bodies of one hand (``side`` = ``"L"`` or ``"R"``), in table order."""
        return [i for i, n in enumerate(self.body_names) if n.startswith(f"{side}_") and n[2:-1] in FINGER_NAMES]

    def groups(self) -> dict[str, dict[str, list[int]]]:
        """Named index groups: for each, the body indices and the actuated DoF indices.

        DoF ``3·(b−1) + k`` is hinge axis ``k`` of body ``b`` (the root has no actuated DoF).
        """
        names = self.body_names
        left, right = self.hand_bodies("L"), self.hand_bodies("R")
        hands = set(left) | set(right)
        body_joints = [i for i in range(1, len(names)) if i not in hands]
        fingertips = [i for i in sorted(hands) if names[i].endswith("3")]
        wrists = [names.index("L_Wrist"), names.index("R_Wrist")]

        def dofs(bodies: list[int]) -> list[int]:
            return [3 * (b - 1) + k for b in bodies if b > 0 for k in range(3)]

        out = {}
        for key, bodies in (
            ("body_joints", body_joints),
            ("left_hand", left),
            ("right_hand", right),
            ("hands", sorted(hands)),
            ("fingertips", fingertips),
            ("wrists", wrists),
        ):
            out[key] = {"bodies": bodies, "dofs": dofs(bodies)}
        return out

    def dof_limits(self) -> np.ndarray:
        """Hinge limits [dof_count, 2] in radians."""
        return np.concatenate([b.range_rad for b in self.bodies[1:]], axis=0)

    def dof_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """PD stiffness and damping per actuated DoF."""
        kp = np.repeat([b.kp for b in self.bodies[1:]], 3).astype(np.float64)
        kd = np.repeat([b.kd for b in self.bodies[1:]], 3).astype(np.float64)
        return kp, kd

    def rest_body_positions(self) -> np.ndarray:
        """Body origins [body_count, 3] in the rest pose, root at (0, 0, root_height) [m]."""
        parents = self.parent_indices()
        pos = np.zeros((self.body_count, 3))
        pos[0] = (0.0, 0.0, self.root_height)
        for i in range(1, self.body_count):
            pos[i] = pos[parents[i]] + np.asarray(self.bodies[i].pos)
        return pos


class HumanoidSpecError(ValueError):
    """The humanoid table is malformed; the message names the file, the entry and the fix."""


def _vec(values, n: int, where: str) -> tuple[float, ...]:
    arr = tuple(float(v) for v in values)
    if len(arr) != n or not all(math.isfinite(v) for v in arr):
        raise HumanoidSpecError(f"{where}: expected {n} finite numbers, got {values!r}")
    return arr


def _effort_limit(value, path: Path) -> float | None:
    if value is None:
        return None
    try:
        limit = float(value)
    except (TypeError, ValueError):
        limit = math.nan
    if not math.isfinite(limit) or limit <= 0:
        raise HumanoidSpecError(f"{path}: effort_limit must be a positive torque [N*m] or null (unlimited), got {value!r}")
    return limit


def load_humanoid_spec(path: str | Path | None = None) -> HumanoidSpec:
    """Read and validate a humanoid table (YAML). Defaults to the shipped SMPL-X mean-shape humanoid."""
    path = Path(path) if path is not None else assets_dir() / "smplx_humanoid.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"humanoid table {path} does not exist; pass the path of a YAML table like assets/smplx_humanoid.yaml")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise HumanoidSpecError(f"{path}: not valid YAML ({err})") from err
    for key in ("name", "bodies", "root_height", "armature"):
        if key not in doc:
            raise HumanoidSpecError(f"{path}: missing top-level key {key!r}")
    bodies = []
    seen: set[str] = set()
    for i, raw in enumerate(doc["bodies"]):
        where = f"{path}: body #{i} ({raw.get('name', '?')})"
        name = raw["name"]
        parent = raw.get("parent")
        if (parent is None) != (i == 0):
            raise HumanoidSpecError(f"{where}: only the first body (the root) may have no parent")
        if parent is not None and parent not in seen:
            raise HumanoidSpecError(f"{where}: parent {parent!r} must be listed before its child (depth-first order)")
        g = raw["geom"]
        if g["type"] == "capsule":
            geom = GeomSpec(type="capsule", radius=float(g["radius"]), fromto=_vec(g["fromto"], 6, where))
            if geom.radius <= 0:
                raise HumanoidSpecError(f"{where}: capsule radius must be positive, got {geom.radius}")
        elif g["type"] == "box":
            geom = GeomSpec(type="box", half=_vec(g["half"], 3, where), at=_vec(g["at"], 3, where))
            if min(geom.half) <= 0:
                raise HumanoidSpecError(f"{where}: box half-sizes must be positive, got {geom.half}")
        else:
            raise HumanoidSpecError(f"{where}: geom type must be 'capsule' or 'box', got {g['type']!r}")
        rng = tuple(tuple(float(v) for v in r) for r in raw.get("range_deg", ()))
        if parent is not None:
            if len(rng) != 3 or any(len(r) != 2 or r[0] >= r[1] for r in rng):
                raise HumanoidSpecError(f"{where}: range_deg must hold 3 (lower, upper) pairs with lower < upper")
            if float(raw.get("kp", 0.0)) <= 0 or float(raw.get("kd", -1.0)) < 0:
                raise HumanoidSpecError(f"{where}: kp must be > 0 and kd >= 0")
        bodies.append(
            BodySpec(
                name=name,
                parent=parent,
                pos=_vec(raw["pos"], 3, where),
                geom=geom,
                density=float(raw["density"]),
                ref_mass=float(raw.get("ref_mass", 0.0)),
                kp=float(raw.get("kp", 0.0)),
                kd=float(raw.get("kd", 0.0)),
                range_deg=rng,
            )
        )
        seen.add(name)
    exclude = tuple((str(a), str(b)) for a, b in doc.get("self_collision_exclude", ()))
    for a, b in exclude:
        if a not in seen or b not in seen:
            raise HumanoidSpecError(f"{path}: self_collision_exclude names an unknown body in ({a}, {b})")
    groups = tuple(tuple(str(b) for b in g) for g in doc.get("self_collision_groups", ()))
    member: dict[str, int] = {}
    for k, g in enumerate(groups):
        for b in g:
            if b not in seen:
                raise HumanoidSpecError(f"{path}: self_collision_groups names an unknown body {b!r}")
            if b in member:
                raise HumanoidSpecError(f"{path}: body {b!r} is in two self_collision_groups; a body may be in one")
            member[b] = k
    for a, b in exclude:
        if member.get(a, -1) < 0 or member.get(a) != member.get(b, -2):
            raise HumanoidSpecError(
                f"{path}: excluded pair ({a}, {b}) is not inside one self_collision_group; add both to the same group"
            )
    return HumanoidSpec(
        name=str(doc["name"]),
        bodies=tuple(bodies),
        root_height=float(doc["root_height"]),
        armature=float(doc["armature"]),
        friction=float(doc.get("friction", 1.0)),
        effort_limit=_effort_limit(doc.get("effort_limit"), path),
        self_collision_exclude=exclude,
        self_collision_groups=groups,
        source=path,
    )
