"""Time tracks for the motion generator: minimum-jerk keyframes and footstep plans, evaluated densely."""

from __future__ import annotations

import math

import numpy as np


def minjerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 10s³ − 15s⁴ + 6s⁵ of s clamped to [0, 1] (zero velocity and acceleration at both ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class Keys:
    """A keyframed vector track: between successive keys the value moves along a minimum-jerk blend."""

    def __init__(self, value, t0: float = 0.0):
        self.times = [float(t0)]
        self.values = [np.asarray(value, dtype=np.float64).copy()]

    @property
    def last(self) -> np.ndarray:
        return self.values[-1].copy()

    def to(self, t: float, value) -> Keys:
        """Arrive at ``value`` at time ``t`` (holding the previous value if ``t`` is not after the last key)."""
        t = float(t)
        if t <= self.times[-1] + 1e-6:
            self.values[-1] = np.asarray(value, dtype=np.float64).copy()
            return self
        self.times.append(t)
        self.values.append(np.asarray(value, dtype=np.float64).copy())
        return self

    def hold(self, t: float) -> Keys:
        """Keep the current value until time ``t``."""
        return self.to(t, self.values[-1])

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """Values [T, D] at times t [T]."""
        times = np.asarray(self.times)
        vals = np.stack(self.values)
        if len(times) == 1:
            return np.repeat(vals, len(t), axis=0)
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        tau = (t - times[i]) / (times[i + 1] - times[i])
        s = minjerk(tau)[:, None]
        return vals[i] + (vals[i + 1] - vals[i]) * s


def wrap_angle(a):
    """Angles wrapped to (−π, π]."""
    return np.remainder(np.asarray(a) + math.pi, 2.0 * math.pi) - math.pi


class Footsteps:
    """Where two feet stand over time: initial poses and a list of steps (lift, move, land).

    Feet are given by their ankle-origin (x, y) and heading; during a step of normalised time s the
    lift follows h·sin²(π·s) (smooth at lift-off and touch-down) and the foot moves horizontally along a
    minimum-jerk blend over s ∈ [lead, 1 − lead], so it leaves and meets the floor vertically.
    """

    lead = 0.1
    """Fraction of the step at each end in which the foot only lifts / lowers."""

    def __init__(self, xy: np.ndarray, yaw: np.ndarray):
        self.xy0 = np.asarray(xy, dtype=np.float64).copy()  # [2, 2]
        self.yaw0 = np.asarray(yaw, dtype=np.float64).copy()  # [2]
        self.xy = self.xy0.copy()
        self.yaw = self.yaw0.copy()
        self.steps: list[tuple[int, float, float, np.ndarray, float, float]] = []

    def step(self, side: int, t0: float, duration: float, xy, yaw: float, height: float) -> float:
        """Move foot ``side`` (0 left, 1 right) to ``xy``/``yaw`` over [t0, t0 + duration]; returns the landing time."""
        xy = np.asarray(xy, dtype=np.float64)
        yaw = float(self.yaw[side] + wrap_angle(yaw - self.yaw[side]))
        self.steps.append((side, float(t0), float(t0 + duration), xy.copy(), yaw, float(height)))
        self.xy[side] = xy
        self.yaw[side] = yaw
        return t0 + duration

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Foot (x, y) [T, 2, 2], heading [T, 2] and lift [T, 2] at times t [T]."""
        n = len(t)
        xy = np.repeat(self.xy0[None], n, axis=0)
        yaw = np.repeat(self.yaw0[None], n, axis=0)
        lift = np.zeros((n, 2))
        cur_xy = self.xy0.copy()
        cur_yaw = self.yaw0.copy()
        for side, t0, t1, nxy, nyaw, h in sorted(self.steps, key=lambda s: s[1]):
            s_lin = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
            s = minjerk((s_lin - self.lead) / (1.0 - 2.0 * self.lead))
            after = t >= t0
            xy[after, side] = cur_xy[side] + (nxy - cur_xy[side]) * s[after, None]
            yaw[after, side] = cur_yaw[side] + (nyaw - cur_yaw[side]) * s[after]
            during = (t > t0) & (t < t1)
            lift[during, side] = h * np.sin(math.pi * s_lin[during]) ** 2
            cur_xy[side] = nxy
            cur_yaw[side] = nyaw
        return xy, yaw, lift
