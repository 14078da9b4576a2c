"""A procedural dexterous motion set: standing, reaching, bending, squatting, stepping, walking, carrying, and
picking objects off a table.

Every clip is written by seeded code as task-space tracks (feet, weight on each foot, trunk posture,
hand targets, gaze, finger synergies; see :mod:`._posing`) and solved into the humanoid's hinges by
inverse kinematics with the centre of mass kept over the support feet. In most kinds hand motion comes from
grasp synergies blended over time and is paired at random with the body motion, as the paper pairs AMASS
bodies with GRAB hands. The two pick kinds are the grasp task's own motion, hands and body together: from a
standing start one hand or both reach a grasp point on a table top (0.685–0.785 m high, 0.30–0.45 m ahead of the
standing pelvis), close in one synergy, lift, perhaps turn away and back, and put the object back ("pick"), or lift
it and turn, step or walk holding it ("pick_carry"). Clip ``i`` depends only on ``(seed, i)``.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch

from ..sim import HumanoidSpec, load_humanoid_spec
from ._clip import MotionClip
from ._posing import PoseChannels, Poser, smooth_root_path
from ._synergies import GRASP_SYNERGIES, hand_dof_indices, synergy_templates
from ._tracks import Footsteps, Keys, wrap_angle

MOTION_KINDS: tuple[str, ...] = (
    "stand", "reach", "bimanual", "bend_squat", "step", "walk", "carry", "pick", "pick_carry",
)
"""What a procedural clip shows, in :attr:`ProceduralMotionCfg.kind_weights` order."""

_D = math.pi / 180.0
_MIDFOOT = 0.045
"""Support centre of a foot ahead of its ankle origin [m]."""
_COM_HEIGHT = 0.91
"""Centre of mass above the floor when standing [m] (the humanoid's, measured on a standing clip)."""
_BODY_AHEAD = 0.07
"""Trunk axis ahead of the ankles' midpoint when standing [m] (reach targets are sampled around it)."""
_ARM_REACH = 0.5
"""Comfortable distance from shoulder to grasp point [m] (the arm's full reach is ~0.58 m)."""


@dataclass(frozen=True, kw_only=True)
class ProceduralMotionCfg:
    """What :func:`generate_procedural_motions` makes. Walking and pick-and-carry clips last at least 8 s."""

    seed: int = 0
    """Seed of the whole set (clip i uses the generator seeded with (seed, i))."""
    clip_count: int = 400
    """Number of clips (400 clips of 5–15 s ≈ 1.2 h)."""
    duration_range: tuple[float, float] = (5.0, 15.0)
    """Shortest and longest clip [s]."""
    fps: float = 30.0
    """Frame rate [Hz]."""
    kind_weights: tuple[float, ...] = (0.06, 0.18, 0.10, 0.12, 0.10, 0.14, 0.08, 0.11, 0.11)
    """Relative frequency of each of :data:`MOTION_KINDS` (the pick kinds: 22 % of the clips; docs/motion_prior.md)."""
    table_noise: tuple[float, float] = (-0.075, 0.025)
    """Range of the pick kinds' table top around ``table_height`` [m] (the grasp task's ``object_z_range``)."""
    kinds: tuple[str, ...] | None = None
    """If set, clip i is of kind ``kinds[i % len(kinds)]`` instead of a draw by ``kind_weights``."""
    table_height: float = 0.76
    """Height of the table surface that reaches go down to [m]."""
    walk_speed: tuple[float, float] = (0.3, 0.7)
    """Range of walking speeds [m/s]."""
    batch_clips: int = 512
    """Clips solved side by side (bounds memory; the result does not depend on it)."""
    root_smoothing_frames: float = 1.0
    """σ of the Gaussian that low-passes the solved pelvis path before the limbs are solved again for it [frames]
    (0: the first solve's path; :func:`~omnigrasp.motion.smooth_root_path`)."""


# ---- samplers of the pieces of a motion (left-side convention; angles in rad) ---------------------------
def lipm_com_path(zmp: np.ndarray, dt: float, com_height: float = _COM_HEIGHT) -> np.ndarray:
    """The centre of mass's floor path [T, 2] whose zero-moment point is ``zmp`` [T, 2] under the linear inverted
    pendulum, ẍ = ω²(x − p) with ω² = g / ``com_height``: its bounded solution x = K ∗ p, K(t) = (ω/2)·e^(−ω|t|)
    (the clip held at its first and last frame beyond its ends, where the body stands).

    A path drawn straight onto the feet (the centre of mass moved from one foot to the other along a minimum-jerk
    blend) puts the zero-moment point over 20 cm outside the feet whenever the weight shifts quickly: a reference
    that only an external force could follow. Through the pendulum, the centre of mass starts to move before the
    weight does and sways less the faster the steps come, as a person's does.
    """
    omega = math.sqrt(9.81 / com_height)
    half = math.ceil(5.0 / (omega * dt))  # e^(−5): the rest of the kernel is negligible
    k = np.arange(-half, half + 1) * dt
    kernel = np.exp(-omega * np.abs(k))
    kernel /= kernel.sum()
    padded = np.concatenate([np.repeat(zmp[:1], half, 0), zmp, np.repeat(zmp[-1:], half, 0)])
    return np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(zmp.shape[1])], -1)


def _u(rng, lo, hi):
    return float(rng.uniform(lo, hi))


def _idle_arm(rng) -> np.ndarray:
    """Shoulder (x, y, z) and elbow flexion of a relaxed hanging arm."""
    return np.array([_u(rng, -76, -64), _u(rng, -10, 10), _u(rng, -4, 10), _u(rng, -32, -8)]) * _D


def _idle_wrist(rng) -> np.ndarray:
    return np.array([_u(rng, -15, 15), _u(rng, -25, 10), _u(rng, -10, 10)]) * _D


def _reach_wrist(rng) -> np.ndarray:
    """Palm down, palm in (toward the body's midline) or, rarely, palm up."""
    u = rng.random()
    y = _u(rng, -25, 5) if u < 0.45 else (_u(rng, -95, -60) if u < 0.9 else _u(rng, -108, -95))
    return np.array([_u(rng, -20, 20), y, _u(rng, -15, 15)]) * _D


def _idle_posture(rng) -> np.ndarray:
    """(drop [m], pelvis yaw offset, pitch, roll, spine lateral, flexion, twist) of relaxed standing."""
    return np.array([_u(rng, 0.0, 0.015), _u(rng, -6, 6) * _D, _u(rng, -2, 5) * _D, _u(rng, -2, 2) * _D,
                     _u(rng, -4, 4) * _D, _u(rng, -3, 7) * _D, _u(rng, -8, 8) * _D])  # fmt: skip


def _gaze_ahead(rng) -> np.ndarray:
    return np.array([_u(rng, 1.5, 4.0), _u(rng, -1.0, 1.0), _u(rng, 0.9, 1.7)])


def _reach_target(rng, sign: float, table: float, *, cross: bool = True) -> np.ndarray:
    """A grasp-point target around the body (base frame) for the hand on side ``sign`` (+1 left, −1 right).

    High targets stay on the hand's own side, clear of the head; ``cross=False`` keeps any target on the
    hand's own side (while the other hand is reaching too)."""
    u = rng.random()
    if u < 0.4:
        z = table + _u(rng, 0.0, 0.2)
    elif u < 0.75:
        z = _u(rng, 0.95, 1.45)
    elif u < 0.87:
        z = _u(rng, 1.45, 1.75)
    else:
        z = _u(rng, 0.3, table)
    high = z > 1.35
    az = sign * _u(rng, 20 if high else (-25 if cross else 10), 100) * _D
    rad = _u(rng, 0.36 if high else 0.32, 0.5 if z < table else 0.62)
    return np.array([_BODY_AHEAD + rad * math.cos(az), rad * math.sin(az), z])


_SHOULDER = np.array([-0.004, 0.164, 0.535])
"""Left shoulder joint relative to the hip centre, upright [m]."""
_THETA = np.arange(0.0, 81.0, 5.0) * _D
_DROP = np.arange(0.0, 0.41, 0.05)


def _posture_for(targets: np.ndarray, signs: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Trunk posture that brings the shoulders within comfortable reach of the targets (base frame).

    A grid search over trunk pitch θ (hip hinge + spine) and pelvis drop on a rigid-trunk model: the hip
    centre moves back as the trunk leans and the knees bend (balance), the shoulder swings about it.
    Returns the posture vector of :func:`_idle_posture` and the model's shoulder positions [n, 3].
    """
    th, dr = np.meshgrid(_THETA, _DROP, indexing="ij")
    th, dr = th.ravel(), dr.ravel()
    twist = float(np.clip(np.mean([0.5 * (math.atan2(t[1], t[0] - _BODY_AHEAD) - s * 0.35) for t, s in zip(targets, signs)]), -0.5, 0.5))
    cost = th + 2.5 * dr
    shoulders = []
    for t, s in zip(targets, signs):
        hip = np.stack([_BODY_AHEAD - 0.04 - 0.2 * np.sin(th) - 0.3 * dr, np.zeros_like(th), height - 0.098 - dr], -1)
        sh = _SHOULDER * np.array([1.0, s, 1.0])
        x = sh[0] * np.cos(th) + sh[2] * np.sin(th)
        z = -sh[0] * np.sin(th) + sh[2] * np.cos(th)
        c, si = math.cos(twist), math.sin(twist)
        rel = np.stack([c * x - si * sh[1], si * x + c * sh[1], z], -1)
        shoulders.append(hip + rel)
        d = np.linalg.norm(t - (hip + rel), axis=-1)
        cost = cost + 6.0 * np.maximum(d - _ARM_REACH, 0.0)
    k = int(np.argmin(cost))
    theta, drop = th[k], dr[k]
    pelvis = min(0.6 * theta + 0.5 * drop, _pelvis_pitch_cap(drop))
    spine = min(theta + 0.5 * drop - pelvis, 50 * _D)
    return np.array([drop, 0.3 * twist, pelvis, 0.0, 0.0, spine, 0.7 * twist]), np.stack([sh[k] for sh in shoulders])


def _pelvis_pitch_cap(drop: float) -> float:
    """Largest forward pelvis pitch [rad] at a pelvis drop [m]: deep squats fold the thighs up, and the hip
    flexion (thigh angle + pelvis pitch) must stay within its range."""
    return 0.96 - 1.6 * drop


def _thorax_for(target: np.ndarray, rng) -> np.ndarray:
    """Collar elevation for high targets and protraction for far ones."""
    up = np.clip((target[2] - 1.3) / 0.4, 0.0, 1.0) * _u(rng, 8, 15)
    fwd = np.clip((target[0] - _BODY_AHEAD) / 0.6, 0.0, 1.0) * _u(rng, 3, 8)
    return np.array([up, 0.0, -fwd]) * _D


def _pair(az: float, rad: float, z: float, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right hand targets on either side of an object at azimuth ``az``, distance ``rad``, height ``z``."""
    c = np.array([_BODY_AHEAD + rad * math.cos(az), rad * math.sin(az), z])
    n = np.array([-math.sin(az), math.cos(az), 0.0])
    return c + half * n, c - half * n


# ---- one clip -----------------------------------------------------------------------------------------
class _ClipScript:
    """The tracks of one clip and the programs that write them."""

    def __init__(self, rng: np.random.Generator, duration: float, cfg: ProceduralMotionCfg, templates: np.ndarray, hand_lo, hand_hi):
        self.rng = rng
        self.cfg = cfg
        self.T = duration
        self.t = np.arange(round(duration * cfg.fps) + 1) / cfg.fps
        self.height = _u(rng, 0.915, 0.935)
        self.hw = _u(rng, 0.07, 0.11)
        yaw0 = _u(rng, -math.pi, math.pi)
        self.yaw0 = yaw0
        offs = self.stance_offsets(yaw0)
        self.feet = Footsteps(offs, np.array([yaw0, yaw0]) + np.array([_u(rng, -8, 8), _u(rng, -8, 8)]) * _D)
        self.w = Keys([0.5])
        self.path: tuple[np.ndarray, np.ndarray] | None = None
        self.standing_dense: np.ndarray | None = None
        """Per frame, how much the body stands (1) rather than walks (0): the standing sway fades with it."""
        self.posture = Keys(_idle_posture(rng))
        self.arm = [Keys(np.array([0.0, 0.3, 0.3 * s, 1.0])) for s in (1.0, -1.0)]
        self.idle = [Keys(_idle_arm(rng)) for _ in range(2)]
        self.wrist = [Keys(_idle_wrist(rng)) for _ in range(2)]
        self.thorax = [Keys(np.zeros(3)) for _ in range(2)]
        self.gaze = Keys(_gaze_ahead(rng))
        self.swing = 0.0
        self.templates, self.hand_lo, self.hand_hi = templates, hand_lo, hand_hi
        self.hands = [Keys(self.hand_pose()) for _ in range(2)]
        self.sway = np.stack([self.sway_track() for _ in range(2)], -1)

    # ---- helpers --------------------------------------------------------------------------------
    def stance_offsets(self, yaw: float, centre=(0.0, 0.0)) -> np.ndarray:
        """Ankle (x, y) of both feet standing around ``centre`` facing ``yaw`` [2, 2]."""
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([[-0.0045, self.hw], [0.0045, -self.hw]])
        rot = np.array([[c, -s], [s, c]])
        return np.asarray(centre) + local @ rot.T

    def sway_track(self) -> np.ndarray:
        out = np.zeros_like(self.t)
        for _ in range(2):
            out += _u(self.rng, 0.002, 0.008) * np.sin(2 * math.pi * _u(self.rng, 0.1, 0.5) * self.t + _u(self.rng, 0, 6.3))
        return out

    def hand_pose(self, k: int | None = None, closure: float | None = None) -> np.ndarray:
        """Synergy ``k`` (random if None) at a closure (random if None) with per-joint noise, within the limits."""
        if k is None:
            k = int(self.rng.choice(len(GRASP_SYNERGIES), p=[0.2, 0.3, 0.2, 0.15, 0.15]))
        g = closure if closure is not None else (1.0 if k == 0 else _u(self.rng, 0.25, 1.0 if k == 1 else 0.92))
        pose = (1.0 - g) * self.templates[0] + g * self.templates[k] + self.rng.normal(0.0, 2.5 * _D, 45)
        return np.clip(pose, self.hand_lo, self.hand_hi)

    def idle_everything(self, t0: float, t1: float) -> None:
        """Relaxed standing variations of posture, idle arms, weight and gaze over [t0, t1]."""
        rng = self.rng
        t = t0
        self.posture.hold(t0)
        while t < t1 - 1.0:
            t = min(t + _u(rng, 1.5, 3.5), t1)
            self.posture.to(t, _idle_posture(rng))
        self.posture.hold(t1)
        self.look_around(t0, t1)

    def look_around(self, t0: float, t1: float) -> None:
        t = t0
        self.gaze.hold(t0)
        while t < t1 - 0.8:
            t = min(t + _u(self.rng, 0.3, 0.6), t1)
            self.gaze.to(t, _gaze_ahead(self.rng))
            t = min(t + _u(self.rng, 0.6, 2.5), t1)
            self.gaze.hold(t)

    def shift_weight(self, t0: float, t1: float) -> None:
        t = t0
        self.w.hold(t0)
        while t < t1 - 1.0:
            t = min(t + _u(self.rng, 1.5, 4.0), t1)
            self.w.to(t, [_u(self.rng, 0.3, 0.7)])

    # ---- lower-body programs --------------------------------------------------------------------
    def centre_yaw(self) -> tuple[np.ndarray, float]:
        xy = self.feet.xy.mean(0)
        yaw = float(self.feet.yaw[0] + 0.5 * wrap_angle(self.feet.yaw[1] - self.feet.yaw[0]))
        return xy, yaw

    def quasi_static_step(self, t: float, side: int, xy, yaw: float, last: bool, quick: bool = False) -> float:
        """Shift the weight onto the stance foot, step with ``side``, land; returns the landing time."""
        rng = self.rng
        transfer = _u(rng, 0.3, 0.45) if quick else _u(rng, 0.35, 0.6)
        # slow enough that the centre of mass moves at most ~0.8 m/s between far-apart feet
        w_to = 1.0 if side == 0 else 0.0
        feet_apart = float(np.linalg.norm(self.feet.xy[0] - self.feet.xy[1]))
        transfer = max(transfer, 2.3 * feet_apart * abs(w_to - float(self.w.last[0])))
        self.w.hold(t)
        self.w.to(t + transfer, [w_to])
        swing = _u(rng, 0.45, 0.6) if quick else _u(rng, 0.45, 0.7)
        t1 = self.feet.step(side, t + transfer, swing, xy, yaw, _u(rng, 0.03, 0.07))
        self.w.hold(t1)
        if last:
            feet_apart = float(np.linalg.norm(self.feet.xy[0] - self.feet.xy[1]))
            self.w.to(t1 + max(transfer, 1.15 * feet_apart), [0.5])
        return t1

    def turn(self, t: float, dpsi: float) -> float:
        n = max(1, math.ceil(abs(dpsi) / _u(self.rng, 0.6, 0.9)))
        centre, psi = self.centre_yaw()
        lead = 0 if dpsi > 0 else 1
        for k in range(1, n + 1):
            target = self.stance_offsets(psi + dpsi * k / n, centre)
            for j, side in enumerate((lead, 1 - lead)):
                t = self.quasi_static_step(t, side, target[side], psi + dpsi * k / n, last=(k == n and j == 1))
        return t

    def side_step(self, t: float, d: float) -> float:
        centre, psi = self.centre_yaw()
        n = np.array([-math.sin(psi), math.cos(psi)])
        target = self.stance_offsets(psi, centre + d * n)
        lead = 0 if d > 0 else 1
        t = self.quasi_static_step(t, lead, target[lead], psi, last=False)
        return self.quasi_static_step(t, 1 - lead, target[1 - lead], psi, last=True)

    def forward_step(self, t: float, d: float) -> float:
        """Step one foot ``d`` ahead of (or behind) the other and stay staggered, or bring the other alongside."""
        centre, psi = self.centre_yaw()
        f = np.array([math.cos(psi), math.sin(psi)])
        side = int(self.rng.integers(2))
        parallel = self.stance_offsets(psi, centre)
        xy = parallel[side] + d * f
        if self.rng.random() < 0.5:  # stay in the staggered stance
            return self.quasi_static_step(t, side, xy, psi, last=True)
        t = self.quasi_static_step(t, side, xy, psi, last=False)
        target = self.stance_offsets(psi, centre + d * f)
        return self.quasi_static_step(t, 1 - side, target[1 - side], psi, last=True)

    def stepping(self, t0: float, t1: float) -> None:
        """A sequence of quasi-static turns and steps, with pauses, over [t0, t1]."""
        rng = self.rng
        t = t0 + _u(rng, 0.3, 1.2)
        self.shift_weight(0.0, t)
        while t < t1 - 3.0:
            u = rng.random()
            if u < 0.45:
                t = self.turn(t, float(rng.choice([-1, 1])) * _u(rng, 25, 150) * _D)
            elif u < 0.75:
                t = self.side_step(t, float(rng.choice([-1, 1])) * _u(rng, 0.1, 0.28))
            else:
                t = self.forward_step(t, float(rng.choice([-1, 1])) * _u(rng, 0.12, 0.3))
            t += _u(rng, 0.6, 0.7) + _u(rng, 0.0, 1.5)

    def walk(self, t0: float, t1: float) -> None:
        """Start from standing, walk a winding path at a changing speed, stop and stand.

        The centre of mass follows the path and sways toward the stance foot (all the way at standstill,
        partly at speed: weight keys at mid-swing give a smooth sway); the first and last steps are
        quasi-static, with the weight shifted onto the stance foot before the other lifts.
        """
        rng, cfg = self.rng, self.cfg
        t_start, t_stop = t0 + _u(rng, 0.8, 1.5), t1 - _u(rng, 2.6, 3.0)
        v = Keys([0.0], t_start)
        w_turn = Keys([0.0], t_start)
        t = t_start + _u(rng, 0.8, 1.2)
        v.to(t, [_u(rng, *cfg.walk_speed)])
        while t < t_stop - 2.5:
            t += _u(rng, 1.5, 3.0)
            v.to(min(t, t_stop - 1.2), [_u(rng, *cfg.walk_speed)])
            w_turn.to(min(t, t_stop - 1.2), [0.0 if rng.random() < 0.4 else _u(rng, -0.45, 0.45)])
        v.hold(t_stop - 1.0).to(t_stop, [0.0])
        w_turn.hold(t_stop - 1.0).to(t_stop, [0.0])
        dt = 1.0 / cfg.fps
        speed, omega = v(self.t)[:, 0], w_turn(self.t)[:, 0]
        psi = self.yaw0 + np.concatenate([[0.0], np.cumsum(omega[:-1]) * dt])
        step_xy = np.stack([np.cos(psi), np.sin(psi)], -1) * (speed * dt)[:, None]
        xy = self.feet.xy0.mean(0) + np.concatenate([[np.zeros(2)], np.cumsum(step_xy[:-1], 0)])
        self.path = (xy, psi)
        self.standing_dense = 1.0 - np.clip(speed / 0.3, 0.0, 1.0)

        def at(tq):
            i = int(np.clip(round(tq * cfg.fps), 0, len(self.t) - 1))
            return xy[i], float(psi[i])

        period = _u(rng, 0.45, 0.55)  # flat feet (no heel strike / toe-off) limit the step length
        swing, ds = 0.8 * period, 0.2 * period
        stance = swing + 2 * ds
        side = int(rng.integers(2))
        t = t_start + 0.1
        h = _u(rng, 0.04, 0.07)
        self.swing = _u(rng, 8.0, 18.0) * _D
        self.w.hold(t - 0.45).to(t, [1.0 if side == 0 else 0.0])
        first = True
        while True:
            land = t + swing
            mid_xy, mid_psi = at(land + 0.5 * stance)
            if land + 0.5 * stance >= t_stop:
                break
            if not first:  # the weight moves onto the stance foot in the double support before the lift-off
                self.w.to(t, [1.0 if side == 0 else 0.0])
            first = False
            self.feet.step(side, t, swing, self.stance_offsets(mid_psi, mid_xy)[side], mid_psi, h)
            self.w.hold(land)  # and stays there through the swing
            side = 1 - side
            t = land + ds
        end_xy, end_psi = at(t_stop)
        final = self.stance_offsets(end_psi, end_xy)
        for k in range(2):
            t = self.quasi_static_step(t, side, final[side], end_psi, last=(k == 1), quick=True)
            side = 1 - side

    # ---- upper-body programs --------------------------------------------------------------------
    def reach_one(
        self, s: int, t: float, t_end: float, target, *, two: tuple | None = None, look: bool = True,
        wrist: np.ndarray | None = None,
    ) -> float:
        """Reach with side ``s`` (or both, ``two`` = (left target, right target)) to a target; returns time.

        Two hands hold an object between their palms (palms facing in). ``wrist``: keep this wrist pose (a hand that
        holds something) instead of drawing one."""
        rng = self.rng
        sides = (0, 1) if two else (s,)
        targets = two if two else (target,)
        signs = np.array([1.0 if k == 0 else -1.0 for k in sides])
        posture, shoulders = _posture_for(np.stack(targets), signs, self.height)
        # targets the posture cannot bring within reach are pulled in toward their shoulder
        targets = tuple(sh + (tt - sh) * min(1.0, _ARM_REACH / max(np.linalg.norm(tt - sh), 1e-6)) for tt, sh in zip(targets, shoulders))
        dist = max(float(np.linalg.norm(tt[:2] - np.array([_BODY_AHEAD, 0.0]))) for tt in targets)
        move = _u(rng, 0.7, 1.2) + 0.5 * dist
        self.posture.hold(t).to(t + move, posture)
        if look:
            self.gaze.hold(t).to(t + 0.5 * move, np.mean(targets, 0))
        if wrist is None:
            wrist = np.array([_u(rng, -15, 15), _u(rng, -95, -65), _u(rng, -10, 10)]) * _D if two else _reach_wrist(rng)
        for k, tt in zip(sides, targets):
            r = self.arm[k].last[0]
            if r < 0.5:
                self.arm[k].hold(t).to(t + 1e-3, [0.0, *tt])
            self.arm[k].hold(t + 1e-3).to(t + move, [1.0, *tt])
            self.wrist[k].hold(t).to(t + 0.8 * move, wrist)
            self.thorax[k].hold(t).to(t + move, _thorax_for(tt, rng))
        return min(t + move, t_end)

    def release(self, sides, t: float, *, posture: bool = True) -> float:
        """Bring the arms of ``sides`` back to idle (and, with ``posture``, the trunk and gaze too)."""
        rng = self.rng
        back = _u(rng, 0.7, 1.2)
        for k in sides:
            tgt = self.arm[k].last
            self.arm[k].hold(t).to(t + back, [0.0, *tgt[1:]])
            self.wrist[k].hold(t).to(t + back, _idle_wrist(rng))
            self.thorax[k].hold(t).to(t + back, np.zeros(3))
        if posture:
            self.posture.hold(t).to(t + back, _idle_posture(rng))
            self.gaze.hold(t).to(t + 0.6 * back, _gaze_ahead(rng))
        return t + back

    def hold_all(self, t: float, *, look: bool = True) -> None:
        for trk in (self.posture, *self.arm, *self.wrist, *self.thorax):
            trk.hold(t)
        if look:
            self.gaze.hold(t)

    def reaches(self, t0: float, t1: float) -> None:
        rng, table = self.rng, self.cfg.table_height
        s = int(rng.integers(2))
        t = t0 + _u(rng, 0.2, 1.0)
        self.hold_all(t)
        while t < t1 - 2.5:
            side = s if rng.random() < 0.8 else 1 - s
            if self.arm[1 - side].last[0] > 0.5:  # the other hand goes back as this one reaches
                self.release((1 - side,), t, posture=False)
            t = self.reach_one(side, t, t1, _reach_target(rng, 1.0 if side == 0 else -1.0, table))
            t += _u(rng, 0.3, 1.2)
            self.hold_all(t)
            if rng.random() < 0.55 or t > t1 - 4.0:
                t = self.release((side,), t) + _u(rng, 0.2, 1.2)
                self.hold_all(t)

    def bimanual(self, t0: float, t1: float) -> None:
        rng, table = self.rng, self.cfg.table_height
        t = t0 + _u(rng, 0.2, 1.0)
        self.hold_all(t)
        while t < t1 - 4.0:
            az = _u(rng, -30, 30) * _D
            rad = _u(rng, 0.32, 0.52)
            z = table + _u(rng, 0.0, 0.2) if rng.random() < 0.6 else _u(rng, 0.95, 1.35)
            half = _u(rng, 0.12, 0.22)
            t = self.reach_one(0, t, t1, None, two=_pair(az, rad, z, half)) + _u(rng, 0.3, 0.8)
            self.hold_all(t)
            for _ in range(int(rng.integers(1, 3))):
                if t > t1 - 3.0:
                    break
                az = float(np.clip(az + _u(rng, -40, 40) * _D, -50 * _D, 50 * _D))
                z = float(np.clip(z + _u(rng, -0.1, 0.35), table, 1.5))
                t = self.reach_one(0, t, t1, None, two=_pair(az, _u(rng, 0.3, 0.45), z, half)) + _u(rng, 0.3, 1.2)
                self.hold_all(t)
            t = self.release((0, 1), t) + _u(rng, 0.2, 1.0)
            self.hold_all(t)

    def carry(self, t0: float, t1: float, *, moving: bool) -> None:
        """Hold an imaginary object with two hands in front, or one hand at the side or front."""
        rng = self.rng
        look = not moving
        t = t0 + _u(rng, 0.2, 0.8)
        self.hold_all(t, look=look)
        u = rng.random()
        if u < 0.65:
            rad, z, half = _u(rng, 0.28, 0.4), _u(rng, 0.95, 1.2), _u(rng, 0.12, 0.2)
            t = self.reach_one(0, t, t1, None, two=_pair(0.0, rad, z, half), look=look)
            if not moving:  # raise, lower, turn the object while standing
                while t < t1 - 2.5:
                    t += _u(rng, 0.5, 1.5)
                    self.hold_all(t)
                    t = self.reach_one(0, t, t1, None, two=_pair(_u(rng, -25, 25) * _D, _u(rng, 0.25, 0.42), _u(rng, 0.9, 1.35), half))
            self.hold_all(t1, look=look)
            return
        s = int(rng.integers(2))
        sign = 1.0 if s == 0 else -1.0
        if u < 0.85:  # tray-like: forearm forward, palm up
            target = np.array([_BODY_AHEAD + _u(rng, 0.3, 0.4), sign * _u(rng, 0.15, 0.22), _u(rng, 0.95, 1.1)])
            t = self.reach_one(s, t, t1, target, look=look)
            self.wrist[s].hold(t).to(t + 0.8, np.array([0.0, -100.0, 0.0]) * _D)
        else:  # suitcase: arm straight down, close to the body
            self.idle[s].hold(t).to(t + 0.8, np.array([-76.0, 0.0, 2.0, -6.0]) * _D)
        self.hold_all(t1, look=look)

    def bend_squat(self, t0: float, t1: float) -> None:
        rng, table = self.rng, self.cfg.table_height
        t = t0 + _u(rng, 0.2, 1.0)
        self.hold_all(t)
        while t < t1 - 4.0:
            u = rng.random()
            if u < 0.35:  # bend at the hips, arms hanging
                p = _idle_posture(rng)
                th = _u(rng, 25, 70) * _D
                p[0], p[2], p[5] = _u(rng, 0.0, 0.06), 0.6 * th, 0.4 * th
                down = _u(rng, 1.0, 1.8)
                self.posture.hold(t).to(t + down, p)
                self.gaze.hold(t).to(t + 0.5 * down, np.array([_u(rng, 0.6, 1.5), _u(rng, -0.4, 0.4), 0.0]))
                t += down + _u(rng, 0.5, 2.0)
            elif u < 0.65:  # squat, arms forward for balance or on the knees' height
                p = _idle_posture(rng)
                p[0], p[5] = _u(rng, 0.18, 0.4), _u(rng, 5, 20) * _D
                p[2] = min(_u(rng, 12, 30) * _D, _pelvis_pitch_cap(p[0]))
                down = _u(rng, 1.0, 1.8)
                self.posture.hold(t).to(t + down, p)
                if rng.random() < 0.8:
                    z = self.height - p[0] + _u(rng, 0.3, 0.5)
                    for k, sign in ((0, 1.0), (1, -1.0)):
                        tgt = np.array([_BODY_AHEAD + _u(rng, 0.4, 0.5), sign * _u(rng, 0.2, 0.28), z])
                        if self.arm[k].last[0] < 0.5:
                            self.arm[k].hold(t).to(t + 1e-3, [0.0, *tgt])
                        self.arm[k].hold(t + 1e-3).to(t + down, [1.0, *tgt])
                self.gaze.hold(t).to(t + 0.5 * down, _gaze_ahead(rng) * np.array([1.0, 1.0, 0.6]))
                t += down + _u(rng, 0.5, 2.0)
            else:  # pick something low: squat and bend as the target needs
                two = rng.random() < 0.4
                z = _u(rng, 0.15, table - 0.1)
                if two:
                    half = _u(rng, 0.16, 0.22)
                    x = _BODY_AHEAD + _u(rng, 0.35, 0.48)
                    t = self.reach_one(0, t, t1, None, two=(np.array([x, half, z]), np.array([x, -half, z])))
                else:
                    s = int(rng.integers(2))
                    sign = 1.0 if s == 0 else -1.0
                    az = sign * _u(rng, 15, 50) * _D
                    rad = _u(rng, 0.35, 0.48)
                    t = self.reach_one(s, t, t1, np.array([_BODY_AHEAD + rad * math.cos(az), rad * math.sin(az), z]))
                t += _u(rng, 0.3, 1.0)
            self.hold_all(t)
            t = self.release((0, 1), t) + _u(rng, 0.3, 1.2)
            self.hold_all(t)

    def table_grasp(self, t: float, t1: float) -> tuple[float, tuple[int, ...], tuple[np.ndarray, ...]]:
        """Reach from where the arms are to a grasp point on a table top with one hand or both, the reaching hands
        opening on the way and closing there in one synergy each; returns (the time the hands are closed, the
        sides, their targets in the base frame)."""
        rng, cfg = self.rng, self.cfg
        top = cfg.table_height + _u(rng, *cfg.table_noise)
        x, y = _u(rng, 0.30, 0.45), _u(rng, -0.05, 0.05)  # object ahead of the standing pelvis
        z = top + _u(rng, 0.03, 0.12)
        u = rng.random()
        if u < 0.35:
            sides: tuple[int, ...] = (0, 1)
            two = _pair(math.atan2(y, x), math.hypot(x, y), z, _u(rng, 0.07, 0.14))
            arrive = self.reach_one(0, t, t1, None, two=two)
            targets = two
        else:
            sides = (0,) if u < 0.675 else (1,)
            sign = 1.0 if sides[0] == 0 else -1.0
            target = np.array([_BODY_AHEAD + x, y + sign * _u(rng, 0.0, 0.05), z])
            arrive = self.reach_one(sides[0], t, t1, target)
            targets = (self.arm[sides[0]].last[1:],)
        for k in sides:  # open during the approach, close once there
            self.hands[k].hold(t).to(t + 0.6 * (arrive - t), self.hand_pose(0))
            self.hands[k].hold(arrive).to(arrive + _u(rng, 0.3, 0.6),
                                          self.hand_pose(int(rng.integers(1, len(GRASP_SYNERGIES))), _u(rng, 0.75, 1.0)))
        closed = max(self.hands[k].times[-1] for k in sides)
        for k in sides:
            self.hands[k].hold(closed)
        return closed, sides, targets

    def lift(self, t: float, t1: float, sides: tuple[int, ...], targets: tuple[np.ndarray, ...]) -> tuple[float, tuple]:
        """Lift what the hands of ``sides`` hold from ``targets`` (base frame), wrists kept; returns (the time,
        the new targets)."""
        rng = self.rng
        up = np.array([-_u(self.rng, 0.0, 0.1), 0.0, _u(rng, 0.12, 0.35)])
        lifted = tuple(tt + up for tt in targets)
        wrist = self.wrist[sides[0]].last
        if len(sides) == 2:
            t = self.reach_one(0, t, t1, None, two=lifted, wrist=wrist)
        else:
            t = self.reach_one(sides[0], t, t1, lifted[0], wrist=wrist)
        for k in sides:
            self.hands[k].hold(t)
        return t, lifted

    def carry_point(self, target: np.ndarray, side: int, both: bool) -> np.ndarray:
        """Where a held object goes to be carried (base frame): as the carry kind holds one, at least 0.28 m ahead
        of the trunk axis and 0.95–1.2 m high, a one-hand grasp at least 0.12 m out to its own side (nearer, the
        upper arm crosses the chest)."""
        rng = self.rng
        x = max(target[0] - _u(rng, 0.0, 0.1), _BODY_AHEAD + 0.28)
        z = min(max(target[2], 0.95) + _u(rng, 0.0, 0.1), 1.2)
        y = target[1]
        if not both:
            sign = 1.0 if side == 0 else -1.0
            y = sign * max(sign * y, 0.12)
        return np.array([x, y, z])

    def relax_hand(self, k: int, t0: float, t1: float) -> None:
        """A hand that does not grasp: a relaxed, slightly closed pose that changes now and then over [t0, t1]."""
        t = t0
        self.hands[k].hold(t0)
        while t < t1 - 1.0:
            t = min(t + _u(self.rng, 0.6, 1.0), t1)
            self.hands[k].to(t, self.hand_pose(int(self.rng.integers(1, len(GRASP_SYNERGIES))), _u(self.rng, 0.0, 0.35)))
            t = min(t + _u(self.rng, 1.5, 4.0), t1)
            self.hands[k].hold(t)

    def pick(self, t0: float, t1: float) -> None:
        """From standing: grasp something on the table, lift it, hold it, move it or turn away with it and back,
        put it back and let go; again while there is time."""
        rng = self.rng
        t = t0 + _u(rng, 0.4, 1.0)
        self.hold_all(t)
        busy = [t0, t0]  # when each hand last grasped
        while t < t1 - 5.0:
            closed, sides, targets = self.table_grasp(t, t1)
            t, lifted = self.lift(closed + _u(rng, 0.05, 0.25), t1, sides, targets)
            t += _u(rng, 0.3, 1.2)
            self.hold_all(t)
            if rng.random() < 0.5 and t < t1 - 5.5:  # turn away holding it, and back to the table
                turn = float(rng.choice([-1, 1])) * _u(rng, 30, 90) * _D
                t = self.turn(t, turn) + _u(rng, 0.3, 1.0)
                t = self.turn(t, -turn) + _u(rng, 0.2, 0.5)
                self.hold_all(t)
            elif rng.random() < 0.4 and t < t1 - 3.5:  # move it a little before putting it down
                shift = np.array([_u(rng, -0.05, 0.05), _u(rng, -0.12, 0.12), _u(rng, -0.05, 0.1)])
                wrist = self.wrist[sides[0]].last
                moved = tuple(tt + shift for tt in lifted)
                t = self.reach_one(0 if len(sides) == 2 else sides[0], t, t1, None if len(sides) == 2 else moved[0],
                                   two=moved if len(sides) == 2 else None, wrist=wrist) + _u(rng, 0.2, 0.8)
                self.hold_all(t)
            wrist = self.wrist[sides[0]].last
            back = tuple(tt + np.array([0.0, _u(rng, -0.04, 0.04), 0.0]) for tt in targets)
            t = self.reach_one(0 if len(sides) == 2 else sides[0], t, t1, None if len(sides) == 2 else back[0],
                               two=back if len(sides) == 2 else None, wrist=wrist)
            for k in sides:  # let go
                self.hands[k].hold(t).to(t + _u(rng, 0.3, 0.5), self.hand_pose(0))
                busy[k] = t
            t = self.release(sides, t + 0.5) + _u(rng, 0.3, 1.0)
            self.hold_all(t)
        for k in range(2):
            self.relax_hand(k, max(busy[k], self.hands[k].times[-1]), t1)

    def pick_carry(self, t0: float, t1: float) -> None:
        """From standing: grasp something on the table, lift it and, holding it, walk off or turn and step."""
        rng = self.rng
        t = t0 + _u(rng, 0.4, 1.0)
        self.hold_all(t)
        closed, sides, targets = self.table_grasp(t, t1)
        t, lifted = self.lift(closed + _u(rng, 0.05, 0.25), t1, sides, targets)
        walking = t1 - t >= 8.5 and rng.random() < 0.7
        if walking or len(sides) == 2 or rng.random() < 0.5:  # carried in front, upright, clear of the chest
            wrist = self.wrist[sides[0]].last
            near = tuple(self.carry_point(tt, k, len(sides) == 2) for tt, k in zip(lifted, sides, strict=True))
            t = self.reach_one(0 if len(sides) == 2 else sides[0], t, t1, None if len(sides) == 2 else near[0],
                               two=near if len(sides) == 2 else None, wrist=wrist, look=False)
        self.hold_all(t, look=False)
        for k in sides:
            self.hands[k].hold(t1)
        if walking:
            self.walk(t, t1)
            self.look_around(t, t1)
        else:
            t += _u(rng, 0.2, 0.6)
            while t < t1 - 3.0:
                if rng.random() < 0.6:
                    t = self.turn(t, float(rng.choice([-1, 1])) * _u(rng, 30, 150) * _D)
                else:
                    t = self.side_step(t, float(rng.choice([-1, 1])) * _u(rng, 0.1, 0.25))
                t += _u(rng, 0.4, 1.2)
            self.gaze.hold(t1)
        for k in range(2):
            if k not in sides:
                self.relax_hand(k, 0.0, t1)
        self.hold_all(t1, look=False)

    def idle_arms(self, t1: float) -> None:
        """Slow random changes of the idle arm pose (seen wherever an arm does not reach)."""
        for k in range(2):
            t = 0.0
            while t < t1:
                t += _u(self.rng, 1.5, 4.0)
                self.idle[k].to(t, _idle_arm(self.rng))

    def hand_motion(self, t1: float) -> None:
        """Grasp synergies that change every 0.8–3 s, blended over 0.3–0.8 s through a half-open hand.

        Going from one closed synergy to another by way of a mostly open hand keeps the thumb from
        sweeping through the fingers (as people open the hand before a regrasp).
        """
        for k in range(2):
            t = 0.0
            while t < t1:
                t += _u(self.rng, 0.8, 3.0)
                self.hands[k].hold(t)
                t += _u(self.rng, 0.3, 0.5)
                self.hands[k].to(t, 0.5 * (self.hands[k].last + self.hand_pose(0)))
                t += _u(self.rng, 0.4, 0.7)
                self.hands[k].to(t, self.hand_pose())

    # ---- dense channels -------------------------------------------------------------------------
    def channels(self, ankle_z: np.ndarray) -> dict[str, np.ndarray]:
        t = self.t
        n = len(t)
        feet_xy, feet_yaw, lift = self.feet(t)
        if self.path is not None:
            base_xy, base_yaw = self.path
        else:
            base_xy = feet_xy.mean(1)
            base_yaw = feet_yaw[:, 0] + 0.5 * wrap_angle(feet_yaw[:, 1] - feet_yaw[:, 0])
        fwd = np.stack([np.cos(base_yaw), np.sin(base_yaw)], -1)
        left = np.stack([-fwd[:, 1], fwd[:, 0]], -1)
        foot_fwd = np.stack([np.cos(feet_yaw), np.sin(feet_yaw)], -1)
        support_feet = feet_xy + _MIDFOOT * foot_fwd
        # the zero-moment point: on the midfoot of the foot that bears the weight, between the two as it shifts
        w = np.clip(self.w(t)[:, 0], 0.0, 1.0)
        zmp = support_feet[:, 0] * (1.0 - w[:, None]) + support_feet[:, 1] * w[:, None]
        standing = self.standing_dense if self.standing_dense is not None else np.ones(n)
        zmp = zmp + self.sway * standing[:, None]  # the standing sway fades out as the walk speeds up
        com = lipm_com_path(zmp, 1.0 / self.cfg.fps)

        def to_world(p):  # base-frame points [T, 3] → world
            xy = base_xy + p[:, :1] * fwd + p[:, 1:2] * left
            return np.concatenate([xy, p[:, 2:]], -1)

        posture = self.posture(t)
        arm = np.stack([self.arm[k](t) for k in range(2)], 1)
        idle = np.stack([self.idle[k](t) for k in range(2)], 1)
        idle[:, :, 2] -= 1.5 * posture[:, None, 0]  # idle arms forward and out as the knees bend, clear of the thighs
        idle[:, :, 0] += 0.8 * posture[:, None, 0]
        if self.swing > 0.0:
            rel = ((feet_xy[:, 0] - feet_xy[:, 1]) * fwd).sum(-1)
            phase = np.clip(rel / 0.35, -1.0, 1.0)
            carry_free = 1.0 - np.clip(arm[:, :, 0], 0.0, 1.0)
            idle[:, 0, 2] += self.swing * phase * carry_free[:, 0]
            idle[:, 1, 2] -= self.swing * phase * carry_free[:, 1]
            idle[:, 0, 3] -= 0.4 * self.swing * np.clip(-phase, 0, 1)
            idle[:, 1, 3] -= 0.4 * self.swing * np.clip(phase, 0, 1)
        return {
            "base_yaw": base_yaw,
            "foot_pos": np.concatenate([feet_xy, (ankle_z[None, :] + lift)[..., None]], -1),
            "foot_yaw": feet_yaw,
            "com_target": com,
            "pelvis_height": self.height - posture[:, 0],
            "pelvis_tilt": posture[:, 1:4],
            "spine": posture[:, 4:7],
            "gaze": to_world(self.gaze(t)),
            "thorax": np.stack([self.thorax[k](t) for k in range(2)], 1),
            "arm_idle": idle,
            "wrist": np.stack([self.wrist[k](t) for k in range(2)], 1),
            "reach": np.clip(arm[:, :, 0], 0.0, 1.0),
            "reach_target": np.stack([to_world(arm[:, k, 1:]) for k in range(2)], 1),
            "hands": np.stack([self.hands[k](t) for k in range(2)], 1),
            "frames": np.array(n),
        }


class _HandClearance:
    """Smallest distance between the geoms of one hand (capsule proxies) for batches of left-hand poses."""

    def __init__(self, spec: HumanoidSpec, poser: Poser):
        self.fk, self.geo = poser.fk, poser.geo
        self.dofs = hand_dof_indices(spec, "L")
        hand = set(spec.hand_bodies("L")) | {spec.body_index("L_Wrist")}
        owner_a, owner_b = self.geo.cap_body[self.geo.pair_a], self.geo.cap_body[self.geo.pair_b]
        self.sel = torch.nonzero(torch.tensor([int(a) in hand and int(b) in hand for a, b in zip(owner_a, owner_b)])).flatten()

    def __call__(self, poses: torch.Tensor) -> torch.Tensor:
        q = torch.zeros(poses.shape[0], self.fk.spec.dof_count)
        q[:, self.dofs] = poses
        root = torch.zeros(poses.shape[0], 3)
        pos, mat = self.fk.forward(root, torch.eye(3).expand(poses.shape[0], 3, 3), q)
        return self.geo.pair_distances(pos, mat, self.sel).amin(-1)


def _relieve_hand_keys(scripts: list[_ClipScript], clearance: _HandClearance, open_pose: np.ndarray) -> None:
    """Open every finger key pose whose geoms overlap (noise on a closed synergy) until they clear by 2 mm."""
    refs = [(trk, i) for sc in scripts for trk in sc.hands for i in range(len(trk.values))]
    poses = torch.from_numpy(np.stack([trk.values[i] for trk, i in refs])).float()
    target = torch.from_numpy(open_pose).float()
    for _ in range(8):
        bad = clearance(poses) < 0.002
        if not bad.any():
            break
        poses[bad] += 0.25 * (target - poses[bad])
    for (trk, i), pose in zip(refs, poses.double().numpy()):
        trk.values[i] = pose


def _script(kind: str, script: _ClipScript) -> None:
    """Write the tracks of one clip of ``kind``."""
    rng, t1 = script.rng, script.T
    script.idle_arms(t1)
    if kind in ("pick", "pick_carry"):  # hands and body together, written by the program
        relaxed = [script.hand_pose(int(rng.integers(1, len(GRASP_SYNERGIES))), _u(rng, 0.0, 0.3)) for _ in range(2)]
        script.hands = [Keys(h) for h in relaxed]
        if kind == "pick":
            script.pick(0.0, t1)
        else:
            script.pick_carry(0.0, t1)
        return
    script.hand_motion(t1)
    if kind == "walk":
        script.walk(0.0, t1)
        if rng.random() < 0.35:
            script.carry(0.0, t1, moving=True)
        script.look_around(0.0, t1)
        return
    if kind == "step":
        script.stepping(0.0, t1)
        if rng.random() < 0.3:
            script.carry(0.0, t1, moving=True)
            script.look_around(0.0, t1)
        else:
            script.idle_everything(0.0, t1)
        return
    if kind == "carry":
        moving = rng.random() < 0.5
        if moving:
            script.stepping(0.0, t1)
        else:
            script.shift_weight(0.0, t1)
        script.carry(0.0, t1, moving=moving)
        if moving:
            script.look_around(0.0, t1)
        return
    script.shift_weight(0.0, t1)
    if kind == "stand":
        script.idle_everything(0.0, t1)
    elif kind == "reach":
        script.reaches(0.0, t1)
    elif kind == "bimanual":
        script.bimanual(0.0, t1)
    elif kind == "bend_squat":
        script.bend_squat(0.0, t1)
    else:
        raise ValueError(f"unknown motion kind {kind!r}; kinds are {MOTION_KINDS}")


@contextmanager
def _one_torch_thread():
    """Run torch single-threaded: the solver's many small tensor ops only lose time to thread hand-offs."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def generate_procedural_motions(
    cfg: ProceduralMotionCfg | None = None, *, spec: HumanoidSpec | None = None, progress: bool = False
) -> list[MotionClip]:
    """Generate the procedural motion set on the CPU (about an hour of motion in well under a minute).

    Clips are named ``proc_<seed>_<index>_<kind>``; ``clip.kind`` is one of :data:`MOTION_KINDS`. Runs
    on one CPU thread (torch's thread count is restored afterwards).
    """
    with _one_torch_thread():
        return _generate(cfg or ProceduralMotionCfg(), spec, progress)


def _generate(cfg: ProceduralMotionCfg, spec: HumanoidSpec | None, progress: bool) -> list[MotionClip]:
    if len(cfg.kind_weights) != len(MOTION_KINDS):
        raise ValueError(f"ProceduralMotionCfg.kind_weights needs {len(MOTION_KINDS)} weights (one per {MOTION_KINDS}), got {len(cfg.kind_weights)}")
    lo_d, hi_d = cfg.duration_range
    if not 1.0 <= lo_d <= hi_d:
        raise ValueError(f"ProceduralMotionCfg.duration_range must satisfy 1 s <= min <= max, got {cfg.duration_range}")
    unknown = set(cfg.kinds or ()) - set(MOTION_KINDS)
    if unknown:
        raise ValueError(f"ProceduralMotionCfg.kinds has unknown kinds {sorted(unknown)}; kinds are {MOTION_KINDS}")
    spec = spec or load_humanoid_spec()
    poser = Poser(spec)
    templates = synergy_templates().double().numpy()
    lim = spec.dof_limits()[hand_dof_indices(spec, "L")]
    rest = spec.rest_body_positions()
    ankle_z = np.array([rest[spec.body_index("L_Ankle"), 2], rest[spec.body_index("R_Ankle"), 2]])
    p = np.asarray(cfg.kind_weights, dtype=np.float64)
    p = p / p.sum()
    scripts: list[tuple[str, str, _ClipScript]] = []
    for i in range(cfg.clip_count):
        rng = np.random.default_rng([cfg.seed, i])
        kind = MOTION_KINDS[int(rng.choice(len(MOTION_KINDS), p=p))]
        if cfg.kinds:
            kind = cfg.kinds[i % len(cfg.kinds)]
        long = kind in ("walk", "pick_carry")
        duration = _u(rng, max(lo_d, 8.0) if long else lo_d, max(hi_d, 8.0) if long else hi_d)
        script = _ClipScript(rng, duration, cfg, templates, lim[:, 0], lim[:, 1])
        _script(kind, script)
        scripts.append((f"proc_{cfg.seed}_{i:04d}_{kind}", kind, script))
    _relieve_hand_keys([sc for _, _, sc in scripts], _HandClearance(spec, poser), templates[0])
    plans = [(name, kind, sc.channels(ankle_z)) for name, kind, sc in scripts]

    clips: list[MotionClip | None] = [None] * len(plans)
    order = sorted(range(len(plans)), key=lambda i: -int(plans[i][2]["frames"]))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(plans), desc="procedural motions", unit="clip")
    for start in range(0, len(order), cfg.batch_clips):
        batch = order[start : start + cfg.batch_clips]
        lengths = torch.tensor([int(plans[i][2]["frames"]) for i in batch])
        t_max = int(lengths[0])
        fields = {}
        for key in PoseChannels.__dataclass_fields__:
            first = plans[batch[0]][2][key]
            arr = np.zeros((len(batch), t_max, *first.shape[1:]), dtype=np.float32)
            for row, i in enumerate(batch):
                v = plans[i][2][key]
                arr[row, : len(v)] = v
            fields[key] = torch.from_numpy(arr)
        channels = PoseChannels(**fields)
        root_pos, root_rot, dof = poser.solve(channels, lengths)
        if cfg.root_smoothing_frames > 0.0:
            path = smooth_root_path(root_pos, lengths, cfg.root_smoothing_frames)
            root_pos, root_rot, dof = poser.solve(channels, lengths, root_pos=path)
        for row, i in enumerate(batch):
            name, kind, _ = plans[i]
            n = int(lengths[row])
            clips[i] = MotionClip(
                name=name,
                fps=cfg.fps,
                root_pos=root_pos[row, :n].clone(),
                root_rot=root_rot[row, :n].clone(),
                dof_pos=dof[row, :n].clone(),
                kind=kind,
            )
        if bar is not None:
            bar.update(len(batch))
    if bar is not None:
        bar.close()
    return [c for c in clips if c is not None]



_GENERATOR_MODULES = ("_procedural", "_posing", "_ik", "_synergies", "_tracks", "_geometry", "_clip")


def generator_fingerprint() -> str:
    """A hash of the procedural generator's code and the humanoid table: caches of generated motion are keyed
    on it, so they go stale as soon as the generator or the skeleton changes."""
    import hashlib
    from pathlib import Path

    from .._paths import assets_dir

    h = hashlib.sha1()
    here = Path(__file__).resolve().parent
    for name in _GENERATOR_MODULES:
        h.update((here / f"{name}.py").read_bytes())
    h.update((assets_dir() / "smplx_humanoid.yaml").read_bytes())
    return h.hexdigest()[:12]
