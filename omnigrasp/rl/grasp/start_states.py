"""Where grasp episodes start: the object's pose on the table, the pre-grasp the reward aims at, the body's pose.

Every episode draws one entry of a :class:`StartStateBank`, built once per env: an object pose on the table
(random yaw, position and height noise), one of the object's pre-grasps that the standing humanoid can
reach from there (checked by whole-upper-body inverse kinematics, :class:`omnigrasp.motion.ReachSolver`), and
the body pose with the wrists at that pre-grasp, moved back along the approach by a random few centimetres.
An episode then starts either standing relaxed (arms hanging, the plain start that evaluation always uses) or,
for a share of training episodes, in that reaching pose with the fingers at the pre-grasp (PGDM's pre-grasp
initialisation; the authors' code starts from a MoCap frame at most 0.5 s before contact, which procedural
objects do not have). Drawing the reward's pre-grasp from reachable ones keeps every episode solvable.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from ...grasps import PreGrasp
from ...motion import ReachSolver, relaxed_standing_pose
from ...rotations import quat_apply, quat_from_yaw, quat_mul, quat_to_matrix
from ...sim import HumanoidSpec

START_POSES = ("relaxed", "tpose")
"""Values of :attr:`StartCfg.pose`."""


@dataclass(kw_only=True)
class StartCfg:
    """How episodes start (the object's pose noise is ``GraspEnvCfg``'s)."""

    pose: str = "relaxed"
    """The plain start: "relaxed" (standing, arms hanging) or "tpose" (every hinge at 0)."""
    pregrasp_share: float = 0.0
    """Share of episodes that start with the hands at their pre-grasp [0, 1] (training; evaluation keeps 0)."""
    pregrasp_share_end: float | None = None
    """Share reached after ``anneal_steps`` policy steps per world, linearly (None: ``pregrasp_share`` throughout)."""
    anneal_steps: int = 0
    """Policy steps per world over which the share goes from ``pregrasp_share`` to ``pregrasp_share_end``."""
    retract_max: float = 0.05
    """A pre-grasp start puts the wrists up to this far back from the pre-grasp, along wrist → object [m]."""
    pregrasp_lead_s: float | None = 0.5
    """A pre-grasp start begins its episode this long before the grasp phase ends (λ) [s], its clock advanced:
    the authors' code starts at most 0.5 s before contact, so the episode spends its steps on closing and lifting
    rather than on holding still; None: at the episode's start, like the plain start."""
    reach_progress: tuple[float, float] = (1.0, 1.0)
    """How far along its reach a pre-grasp start begins, uniform in [lo, hi] over the path's grid points whose pose
    keeps the arms out of the table: 0 is the plain start, 1 the reaching pose, in between the straight joint-space
    path from one to the other, the clock advanced in proportion (a frame of a reach motion shortly before contact,
    as the authors' code starts from MoCap). (0, 1) makes the pre-grasp starts a backward curriculum that joins the
    plain start to the grasp."""
    candidates_per_object: int = 64
    """Object poses (each with a reachable pre-grasp) drawn per object when the bank is built."""
    max_position_error: float = 0.01
    """Largest wrist position error of a reaching pose the bank keeps [m]."""
    max_rotation_error: float = 0.15
    """Largest wrist rotation error of a reaching pose the bank keeps [rad]."""
    table_clearance: float = 0.01
    """A reaching pose is kept only if every arm and hand body origin above the table is this much over its top [m]."""

    def __post_init__(self):
        if self.pose not in START_POSES:
            raise ValueError(f"StartCfg.pose must be one of {START_POSES}, got {self.pose!r}")
        for name in ("pregrasp_share", "pregrasp_share_end"):
            v = getattr(self, name)
            if v is not None and not 0.0 <= v <= 1.0:
                raise ValueError(f"StartCfg.{name} must be in [0, 1], got {v!r}")
        if self.pregrasp_lead_s is not None and self.pregrasp_lead_s < 0.0:
            raise ValueError(f"StartCfg.pregrasp_lead_s must be >= 0 [s] or None, got {self.pregrasp_lead_s!r}")
        lo, hi = self.reach_progress
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError(f"StartCfg.reach_progress must be (lo, hi) with 0 <= lo <= hi <= 1, got {self.reach_progress!r}")
        if self.anneal_steps < 0 or self.candidates_per_object < 1 or self.retract_max < 0.0:
            raise ValueError("StartCfg.anneal_steps and retract_max must be >= 0 and candidates_per_object >= 1")

    def share_at(self, steps: int) -> float:
        """The pre-grasp start share after ``steps`` policy steps per world."""
        if self.pregrasp_share_end is None:
            return self.pregrasp_share
        f = min(1.0, steps / max(self.anneal_steps, 1))
        return self.pregrasp_share + (self.pregrasp_share_end - self.pregrasp_share) * f


def plain_start_pose(spec: HumanoidSpec, pose: str) -> torch.Tensor:
    """Hinge angles [153] of the plain start."""
    if pose == "tpose":
        return torch.zeros(spec.dof_count)
    return relaxed_standing_pose(spec)


@dataclass
class StartStateBank:
    """Start candidates per object: ``yaw`` [O, K], ``offset`` [O, K, 3] (x, y, z of object and table), ``grasp``
    [O, K] (index into the object's pre-grasps), ``reach_q`` [O, K, 153] (the reaching pose), ``valid`` [O, K], and
    ``path_clear`` [O, K, G]: whether the pose at progress g / (G − 1) of the straight path from the plain start to
    the reaching pose keeps the arms and hands out of the table."""

    yaw: torch.Tensor
    offset: torch.Tensor
    grasp: torch.Tensor
    reach_q: torch.Tensor
    valid: torch.Tensor
    path_clear: torch.Tensor

    @property
    def reachable_share(self) -> torch.Tensor:
        """Per object, the share of drawn candidates whose pre-grasp the humanoid reaches [O]."""
        return self.valid.float().mean(-1)

    def draw(self, object_ids: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        """One valid candidate index per world [N] (uniform; any candidate where an object has none valid)."""
        valid = self.valid[object_ids]
        allowed = torch.where(valid.any(-1, keepdim=True), valid, torch.ones_like(valid))
        noise = torch.rand(allowed.shape, generator=generator, device=valid.device).clamp_min(1e-12)
        return _gumbel_pick(allowed, noise)

    def draw_progress(self, object_ids: torch.Tensor, candidates: torch.Tensor, span: tuple[float, float],
                      generator: torch.Generator | None = None) -> torch.Tensor:
        """How far along the path to its reaching pose each world starts [N], uniform over the path's grid points
        in ``span`` whose pose clears the table (the reaching pose itself, 1, where none in the span does)."""
        g = self.path_clear.shape[-1]
        grid = torch.linspace(0.0, 1.0, g, device=self.path_clear.device)
        allowed = self.path_clear[object_ids, candidates] & (grid >= span[0] - 1e-6) & (grid <= span[1] + 1e-6)
        allowed[:, -1] |= ~allowed.any(-1)
        noise = torch.rand(allowed.shape, generator=generator, device=allowed.device).clamp_min(1e-12)
        return grid[_gumbel_pick(allowed, noise)]


def _gumbel_pick(allowed: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
    """A uniform choice among the allowed entries of each row (Gumbel-max over uniform ``noise``) [rows]."""
    return torch.where(allowed, -torch.log(-torch.log(noise)), torch.full_like(noise, -torch.inf)).argmax(-1)


def build_start_bank(
    pregrasps: Sequence[list[PreGrasp]],
    *,
    spec: HumanoidSpec,
    cfg: StartCfg,
    root_pos: torch.Tensor,
    object_xy: tuple[float, float],
    object_rest_height: torch.Tensor,
    table_top: float,
    table_x_range: tuple[float, float],
    xy_range: float,
    z_range: tuple[float, float],
    random_yaw: bool,
    seed: int,
    device: str | torch.device,
    hand_slot_bodies: Sequence[int],
    plain_q: torch.Tensor | None = None,
    path_points: int = 21,
) -> StartStateBank:
    """Draw ``cfg.candidates_per_object`` object poses per object, a pre-grasp for each and the pose that reaches it.

    Args:
        pregrasps: the grasps of each object (canonical frame), as the env's :class:`PreGraspBank` holds them.
        spec: the humanoid; root_pos: its standing root position [3].
        object_xy, object_rest_height [O], table_top: the object's nominal place [m].
        table_x_range: the table top's x extent [m] (arm bodies over it must clear it).
        xy_range, z_range, random_yaw: the start pose noise (``GraspEnvCfg``'s).
        seed: of the draw; device: where the bank lives (the solve runs there too).
        hand_slot_bodies: the humanoid body of each of the 32 pre-grasp hand slots.
        plain_q: the plain start's hinge angles [153] (default: standing relaxed), where the reach paths begin.
        path_points: grid points along each reach path at which ``path_clear`` is checked.
    """
    dev = torch.device(device)
    o_count, k = len(pregrasps), cfg.candidates_per_object
    gen = torch.Generator(device="cpu")
    gen.manual_seed(seed + 7919)
    u = lambda *shape: torch.rand(*shape, generator=gen)  # noqa: E731
    yaw = 2.0 * math.pi * u(o_count, k) if random_yaw else torch.zeros(o_count, k)
    offset = torch.zeros(o_count, k, 3)
    offset[..., :2] = (2.0 * u(o_count, k, 2) - 1.0) * xy_range
    offset[..., 2] = z_range[0] + (z_range[1] - z_range[0]) * u(o_count, k)
    counts = torch.tensor([len(g) for g in pregrasps])
    grasp = (u(o_count, k) * counts[:, None]).long().clamp(max=(counts - 1)[:, None])
    retract = u(o_count, k) * cfg.retract_max

    # the targets: each candidate's wrists (object pose ∘ wrist pose), moved back toward where they came from
    b = o_count * k
    wrist = torch.zeros(b, 2, 7)
    hands = torch.zeros(b, 2, dtype=torch.bool)
    finger_q = torch.zeros(b, 2, 45)
    for o, grasps in enumerate(pregrasps):
        for j in range(k):
            g = grasps[int(grasp[o, j])]
            wrist[o * k + j] = torch.as_tensor(g.wrist_pose, dtype=torch.float32)
            hands[o * k + j] = torch.as_tensor(g.hands)
            finger_q[o * k + j] = torch.as_tensor(g.finger_q, dtype=torch.float32)
    obj_pos = torch.zeros(b, 3)
    obj_pos[:, 0] = object_xy[0] + offset[..., 0].reshape(b)
    obj_pos[:, 1] = object_xy[1] + offset[..., 1].reshape(b)
    obj_pos[:, 2] = table_top + offset[..., 2].reshape(b) + object_rest_height.cpu().repeat_interleave(k)
    obj_rot = quat_from_yaw(yaw.reshape(b)).float()
    q2 = obj_rot[:, None].expand(b, 2, 4)
    w_pos = obj_pos[:, None] + quat_apply(q2, wrist[..., :3])
    w_rot = quat_mul(q2, wrist[..., 3:])
    away = w_pos - obj_pos[:, None]
    away = away / away.norm(dim=-1, keepdim=True).clamp_min(1e-6)
    w_pos = w_pos + away * retract.reshape(b)[:, None, None]

    solver = ReachSolver(spec, device=dev)
    rp = root_pos.to(dev).float().expand(b, 3)
    rm = torch.eye(3, device=dev).expand(b, 3, 3)
    q, pos_err, rot_err = solver.solve(rp, rm, w_pos.to(dev), quat_to_matrix(w_rot).to(dev), hands.to(dev))
    for s, group in enumerate(("left_hand", "right_hand")):
        dofs = torch.tensor(spec.groups()[group]["dofs"], device=dev)
        q[:, dofs] = torch.where(hands[:, s : s + 1].to(dev), finger_q[:, s].to(dev), q[:, dofs])
    ok = ((pos_err <= cfg.max_position_error) & (rot_err <= cfg.max_rotation_error)).all(-1)
    top = offset.reshape(b, 3)[:, 2].to(dev) + table_top
    ok &= _clears_table(spec, q, rp, rm, top, table_x_range, cfg.table_clearance, hand_slot_bodies)
    plain = (plain_q if plain_q is not None else plain_start_pose(spec, "relaxed")).to(dev).float()
    clear = torch.stack([
        _clears_table(spec, plain + f * (q - plain), rp, rm, top, table_x_range, 0.0, hand_slot_bodies)
        for f in torch.linspace(0.0, 1.0, path_points).tolist()
    ], dim=-1)  # fmt: skip
    bank = StartStateBank(
        yaw=yaw.to(dev), offset=offset.to(dev), grasp=grasp.to(dev), reach_q=q.reshape(o_count, k, -1),
        valid=ok.reshape(o_count, k), path_clear=clear.reshape(o_count, k, path_points),
    )  # fmt: skip
    none = [i for i in range(o_count) if not bool(bank.valid[i].any())]
    if none:
        warnings.warn(
            f"{len(none)} of {o_count} objects (e.g. index {none[:5]}) have no pre-grasp the standing humanoid reaches "
            f"from {k} drawn start poses: their episodes aim at unreachable pre-grasps. Synthesise more with "
            "`omnigrasp objects pregrasp SET --rebuild`, or raise StartCfg.candidates_per_object",
            stacklevel=2,
        )
    return bank


def _clears_table(spec, q, root_pos, root_mat, table_top, x_range, clearance, hand_slot_bodies) -> torch.Tensor:
    """Whether every arm and hand body origin over the table's x extent is ``clearance`` above its top [B]."""
    from ...motion import MatrixKinematics

    fk = MatrixKinematics(spec, device=q.device)
    pos, _ = fk.forward(root_pos, root_mat, q)
    arm = [spec.body_index(f"{s}_{n}") for s in "LR" for n in ("Elbow", "Wrist")] + list(hand_slot_bodies)
    p = pos[:, arm]
    over = (p[..., 0] >= x_range[0]) & (p[..., 0] <= x_range[1])
    return ~(over & (p[..., 2] < table_top[:, None] + clearance)).any(-1)
