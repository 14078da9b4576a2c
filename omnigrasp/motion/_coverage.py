"""How well a motion library covers what the grasp task asks of the motion prior.

The grasp task starts with the humanoid standing and an object on a table whose top is near 0.76 m, 0.3–0.45 m in
front of the pelvis (:class:`~omnigrasp.sim.SceneCfg`, :class:`~omnigrasp.rl.grasp.env.GraspEnvCfg`). A prior can
only steer the body into motions its data show, so :func:`grasp_coverage` measures, per frame of a
:class:`~omnigrasp.motion.MotionLib`:

* whether a palm is at the table-top region (:class:`GraspCoverageCfg`; in the stance frame: the standing pelvis
  above the feet, heading of the pelvis) — left, right, both;
* reaches from rest: a palm that enters the region at most ``reach_window_s`` after that hand hung at rest, the feet
  still (the task's standing start);
* each hand's grasp synergy and closure, fitted to the templates (:func:`~omnigrasp.motion.synergy_templates`):
  closed (closure ≥ ``closed_min``) in power, pinch, tripod, lateral; and closed at the table;
* holding while moving: a hand closed in one synergy for at least ``hold_min_s`` while the pelvis walks, turns, or
  the closed hand lifts — and lifts that follow a grasp at the table.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import torch

from ..rotations import quat_yaw
from ._motion_lib import MotionLib
from ._synergies import GRASP_SYNERGIES, hand_dof_indices, mirror_angles, synergy_templates

SIDES = ("left", "right")


@dataclass(frozen=True, kw_only=True)
class GraspCoverageCfg:
    """The grasp task's geometry and the thresholds of :func:`grasp_coverage` (lengths [m], times [s])."""

    region_x: tuple[float, float] = (0.30, 0.45)
    """Grasp points ahead of the standing pelvis (the objects' range)."""
    region_y: tuple[float, float] = (-0.15, 0.15)
    """Grasp points beside it (an object's ±5 cm and a hand on each of its sides)."""
    region_z: tuple[float, float] = (0.70, 0.95)
    """Grasp point heights: table tops of 0.685–0.785 m and objects resting up to ~0.15 m above them."""
    region_margin: float = 0.05
    """A palm this close to the region counts as at it."""
    rest_height: float = 0.95
    """A hand hangs at rest when its palm is below this height ..."""
    rest_ahead: float = 0.20
    """... and no farther ahead of the standing pelvis than this."""
    still_speed: float = 0.05
    """The feet are still when the midpoint of the ankles moves slower than this [m/s]."""
    reach_window_s: float = 3.0
    """A reach from rest reaches the region within this time of the hand's last frame at rest."""
    closed_min: float = 0.5
    """A hand is closed when its closure along its best-fitting synergy is at least this (0 open, 1 the template)."""
    hold_min_s: float = 1.0
    """A hold: the same synergy closed for at least this long."""
    walk_speed: float = 0.25
    """Walking: the pelvis moves faster than this over the floor [m/s]."""
    turn_rate: float = 0.3
    """Turning: the pelvis heading changes faster than this [rad/s]."""
    lift_speed: float = 0.1
    """Lifting: a palm ahead of the body rises faster than this [m/s]."""
    lift_height: float = 0.1
    """A lift after a grasp at the table raises the palm this much above where it closed."""


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of every run of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _hold_runs(shut: np.ndarray, synergy: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of every run of frames closed (``shut``) in one synergy (a change of synergy starts a new run)."""
    out = []
    for a, b in _runs(shut):
        cuts = [a, *(a + 1 + np.flatnonzero(synergy[a + 1 : b] != synergy[a : b - 1])).tolist(), b]
        out += list(pairwise(cuts))
    return out


def fit_synergy(hand: torch.Tensor, templates: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The best-fitting closing synergy and its closure of left-hand poses ``hand`` [F, 45] [rad].

    For each synergy k ≥ 1 of ``templates`` [5, 45] (row 0 the open hand) the closure g_k is the projection of the
    pose onto the line open → template k (clamped to [0, 1.2]); the synergy is the one whose line passes nearest.
    Returns (synergy index in 1..4 [F], closure [F]).
    """
    d = templates[1:] - templates[:1]  # [4, 45]
    rel = hand - templates[0]
    g = ((rel @ d.T) / d.square().sum(-1)).clamp(0.0, 1.2)  # [F, 4]
    residual = (rel[:, None, :] - g[..., None] * d).norm(dim=-1)
    k = residual.argmin(-1)
    return k + 1, g.gather(1, k[:, None])[:, 0]


def grasp_coverage(lib: MotionLib, cfg: GraspCoverageCfg | None = None) -> dict:
    """The coverage figures of ``lib`` (module doc), JSON-serialisable: ``at_table_share`` (of frames),
    ``closed_share`` / ``closed_at_table_share`` / ``holding_while_moving_share`` (of hand-frames: two per frame),
    ``moving_share`` (of frames), the counts ``reaches_from_rest`` and ``lifts_after_table_grasp``, and per clip kind
    its clips and minutes."""
    cfg = cfg or GraspCoverageCfg()
    spec = lib.spec
    pelvis = spec.body_index("Pelvis")
    ankles = [spec.body_index("L_Ankle"), spec.body_index("R_Ankle")]
    rest = torch.as_tensor(spec.rest_body_positions(), dtype=torch.float32)
    ahead = float(rest[pelvis, 0] - rest[ankles, 0].mean())  # the standing pelvis ahead of the ankles
    pos = lib.body_pos.cpu()
    yaw = quat_yaw(lib.root_rot.cpu())
    fwd = torch.stack([torch.cos(yaw), torch.sin(yaw)], -1)
    left = torch.stack([-fwd[:, 1], fwd[:, 0]], -1)
    foot_mid = pos[:, ankles, :2].mean(1)
    origin = foot_mid + ahead * fwd

    templates = synergy_templates()
    lo = torch.tensor([cfg.region_x[0], cfg.region_y[0], cfg.region_z[0]])
    hi = torch.tensor([cfg.region_x[1], cfg.region_y[1], cfg.region_z[1]])
    palm, at_table, closure, synergy = {}, {}, {}, {}
    for side, s in zip(SIDES, "LR", strict=True):
        p = 0.5 * (pos[:, spec.body_index(f"{s}_Wrist")] + pos[:, spec.body_index(f"{s}_Middle1")])
        rel = p[:, :2] - origin
        local = torch.stack([(rel * fwd).sum(-1), (rel * left).sum(-1), p[:, 2]], -1)
        palm[side] = local
        outside = torch.clamp(lo - local, min=0.0) + torch.clamp(local - hi, min=0.0)
        at_table[side] = (outside.norm(dim=-1) <= cfg.region_margin).numpy()
        hand = lib.dof_pos.cpu()[:, hand_dof_indices(spec, s)]
        k, g = fit_synergy(hand if s == "L" else mirror_angles(hand), templates)
        synergy[side], closure[side] = k.numpy(), g.numpy()

    frames = lib.frame_count
    kinds = Counter(lib.kinds)
    minutes = Counter()
    for kind, dur in zip(lib.kinds, lib.clip_duration.tolist(), strict=True):
        minutes[kind] += dur / 60.0
    closed = {side: closure[side] >= cfg.closed_min for side in SIDES}
    out: dict = {
        "clips": lib.clip_count,
        "frames": frames,
        "minutes": round(lib.total_duration / 60.0, 2),
        "kinds": {k: {"clips": kinds[k], "minutes": round(minutes[k], 2)} for k in sorted(kinds)},
        "at_table_share": {
            "left": float(at_table["left"].mean()),
            "right": float(at_table["right"].mean()),
            "both": float((at_table["left"] & at_table["right"]).mean()),
            "either": float((at_table["left"] | at_table["right"]).mean()),
        },
    }
    names = GRASP_SYNERGIES[1:]
    out["closed_share"] = {
        n: float(sum(((synergy[s] == i + 1) & closed[s]).sum() for s in SIDES) / (2 * frames)) for i, n in enumerate(names)
    }
    out["closed_at_table_share"] = {
        n: float(sum(((synergy[s] == i + 1) & closed[s] & at_table[s]).sum() for s in SIDES) / (2 * frames))
        for i, n in enumerate(names)
    }

    # per clip: reaches from rest, holds while moving, lifts after a table grasp
    reaches = Counter()
    hold_frames = Counter()
    moving = Counter()
    lifts = 0
    starts = lib.clip_start.tolist()
    counts = lib.clip_frames.tolist()
    fps = lib.clip_fps.tolist()
    for c0, n, rate in zip(starts, counts, fps, strict=True):
        sl = slice(c0, c0 + n)
        dt = 1.0 / rate
        still = np.zeros(n, dtype=bool)
        walking = np.zeros(n, dtype=bool)
        turning = np.zeros(n, dtype=bool)
        if n > 1:
            mid = foot_mid[sl].numpy()
            still[1:] = np.linalg.norm(np.diff(mid, axis=0), axis=-1) / dt < cfg.still_speed
            still[0] = still[1]
            root = pos[sl, pelvis, :2].numpy()
            speed = np.linalg.norm(np.gradient(root, dt, axis=0), axis=-1)
            rate_yaw = np.abs(np.gradient(np.unwrap(yaw[sl].numpy()), dt))
            walking, turning = speed > cfg.walk_speed, rate_yaw > cfg.turn_rate
        moving["walking"] += int(walking.sum())
        moving["turning"] += int(turning.sum())
        entries = {}
        for side in SIDES:
            local = palm[side][sl].numpy()
            at = at_table[side][sl]
            resting = (local[:, 2] < cfg.rest_height) & (local[:, 0] < cfg.rest_ahead) & still
            entries[side] = []
            last_rest = -math.inf
            for f in range(n):
                if resting[f]:
                    last_rest = f
                if at[f] and (f == 0 or not at[f - 1]) and (f - last_rest) * dt <= cfg.reach_window_s:
                    entries[side].append(f)
            reaches[side] += len(entries[side])
            # holds: runs of one synergy closed
            held = np.zeros(n, dtype=bool)
            runs = _hold_runs(closed[side][sl], synergy[side][sl])
            for a, b in runs:
                if (b - a) * dt >= cfg.hold_min_s:
                    held[a:b] = True
            lifting = np.zeros(n, dtype=bool)
            if n > 1:
                vz = np.gradient(local[:, 2], dt)
                lifting = (vz > cfg.lift_speed) & (local[:, 0] > cfg.rest_ahead)
            hold_frames["walking"] += int((held & walking).sum())
            hold_frames["turning"] += int((held & turning).sum())
            hold_frames["lifting"] += int((held & lifting).sum())
            # a lift after a grasp at the table: the hand closes at the table and, still closed, rises by lift_height
            for a, b in runs:
                if not at[a:b].any():
                    continue
                grasp = a + int(np.flatnonzero(at[a:b])[0])
                if (local[grasp:b, 2] - local[grasp, 2]).max(initial=0.0) >= cfg.lift_height:
                    lifts += 1
        both = [f for f in entries["left"] if any(abs(f - g) * dt <= 0.5 for g in entries["right"])]
        reaches["both"] += len(both)
    out["reaches_from_rest"] = {"left": reaches["left"], "right": reaches["right"], "both": reaches["both"]}
    out["holding_while_moving_share"] = {k: hold_frames[k] / (2 * frames) for k in ("walking", "turning", "lifting")}
    out["moving_share"] = {k: moving[k] / frames for k in ("walking", "turning")}
    out["lifts_after_table_grasp"] = lifts
    return out


def coverage_lines(c: dict) -> list[str]:
    """The figures of :func:`grasp_coverage` as readable lines."""
    pct = lambda d: ", ".join(f"{k} {100 * v:.1f}%" for k, v in d.items())  # noqa: E731
    kinds = ", ".join(f"{k} {v['clips']} ({v['minutes']:.1f} min)" for k, v in c["kinds"].items())
    return [
        f"{c['clips']} clips, {c['minutes']} min, {c['frames']} frames; kinds: {kinds}",
        f"palm at the table-top region: {pct(c['at_table_share'])} of frames",
        f"reaches to it from rest: left {c['reaches_from_rest']['left']}, right {c['reaches_from_rest']['right']}, "
        f"both hands {c['reaches_from_rest']['both']}",
        f"hand closed (share of hand-frames): {pct(c['closed_share'])}",
        f"hand closed at the table: {pct(c['closed_at_table_share'])}",
        f"holding (one synergy closed ≥ 1 s) while: {pct(c['holding_while_moving_share'])} of hand-frames "
        f"(frames walking / turning: {pct(c['moving_share'])})",
        f"lifts after a grasp at the table: {c['lifts_after_table_grasp']}",
    ]
