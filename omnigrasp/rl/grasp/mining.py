"""Hard-negative mining (docs/training.md): objects that fail more often are held by more worlds.

P(object j) = s_j / Σᵢ sᵢ. With ``weighting="rate"`` (the default) s_j is object j's failure rate, failed lifts over
episodes, from counts that fade by ``memory`` at every reassignment; with ``weighting="count"`` (the paper's text and
PHC's code) s_j is the number of failed lifts so far. The two agree when every object runs the same number of
episodes, as in PHC's evaluation passes; in training an object's episodes grow with the worlds it holds, so counts
feed back on themselves (more worlds, more failures counted, more worlds) and keep paying for objects long solved.
Every object stays in at least one world (when there are at least as many worlds as objects). Worlds are grouped by
object in the returned assignment, which is what ``Scene`` replicates fastest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(kw_only=True)
class MiningCfg:
    """When and how objects are reassigned to worlds."""

    interval: int = 0
    """PPO iterations between reassignments (0: no mining)."""
    failure_metric: str = "succ_grasp"
    """The metric whose failures count (a failed lift: Succ_grasp = 0)."""
    weighting: str = "rate"
    """``"rate"``: P(j) ∝ failed lifts / episodes of object j; ``"count"``: P(j) ∝ failed lifts (the paper's form)."""
    memory: float = 0.5
    """Share of the earlier counts kept at each reassignment, in (0, 1] (1: never forget)."""
    seed: int = 0

    def __post_init__(self):
        if self.weighting not in ("rate", "count"):
            raise ValueError(f"MiningCfg.weighting must be 'rate' or 'count', got {self.weighting!r}")
        if not 0.0 < self.memory <= 1.0:
            raise ValueError(f"MiningCfg.memory must be in (0, 1], got {self.memory}")


class HardNegativeMiner:
    """Keeps per-item failure counts (objects of the grasp task, clips of the imitation task) and draws world →
    object assignments from them."""

    def __init__(self, num_objects: int, cfg: MiningCfg | None = None):
        if num_objects < 1:
            raise ValueError("hard-negative mining needs at least one object")
        self.cfg = cfg or MiningCfg()
        self.failures = np.zeros(num_objects, dtype=np.float64)
        """Failed episodes per object so far (faded by ``cfg.memory`` at each :meth:`add`)."""
        self.episodes = np.zeros(num_objects, dtype=np.float64)
        """Episodes per object so far, faded alike."""
        self._rng = np.random.default_rng(self.cfg.seed)

    def add(self, failures: np.ndarray, episodes: np.ndarray) -> None:
        """Add the failures and episode counts [num_objects] observed since the last call; the earlier counts are
        kept at ``cfg.memory`` of their weight."""
        failures = np.asarray(failures, dtype=np.float64)
        if failures.shape != self.failures.shape:
            raise ValueError(f"failures has shape {failures.shape}, expected {self.failures.shape}")
        self.failures = self.cfg.memory * self.failures + np.nan_to_num(failures)
        self.episodes = self.cfg.memory * self.episodes + np.nan_to_num(np.asarray(episodes, dtype=np.float64))

    def scores(self) -> np.ndarray:
        """s_j: the failure rate (objects without an episode yet take the mean rate of the others) or the count."""
        if self.cfg.weighting == "count":
            return self.failures.copy()
        seen = self.episodes > 0
        if not seen.any():
            return np.zeros(len(self.failures))
        rate = np.where(seen, self.failures / np.where(seen, self.episodes, 1.0), 0.0)
        return np.where(seen, rate, rate[seen].mean())

    def probabilities(self) -> np.ndarray:
        """P(j) = s_j / Σ s_i (uniform while no failure was seen)."""
        s = self.scores()
        total = s.sum()
        if total <= 0:
            return np.full(len(s), 1.0 / len(s))
        return s / total

    def assign(self, num_worlds: int) -> list[int]:
        """Object id per world, sorted: each object once (if worlds allow), the rest drawn from P."""
        o = len(self.failures)
        if num_worlds >= o:
            base = list(range(o))
            extra = self._rng.choice(o, size=num_worlds - o, p=self.probabilities()).tolist()
        else:
            base = []
            extra = self._rng.choice(o, size=num_worlds, replace=False, p=_no_zero(self.probabilities())).tolist()
        return sorted(base + extra)

    def state_dict(self) -> dict:
        return {"failures": self.failures.tolist(), "episodes": self.episodes.tolist()}

    def load_state_dict(self, state: dict) -> None:
        failures = np.asarray(state["failures"], dtype=np.float64)
        episodes = np.asarray(state["episodes"], dtype=np.float64)
        if failures.shape != self.failures.shape or episodes.shape != self.episodes.shape:
            raise ValueError(f"mining state for {failures.size} items, this miner has {self.failures.size}")
        self.failures, self.episodes = failures, episodes


def resume_miner(num_items: int, cfg: MiningCfg, state: dict | None, *, drawn: str = "worlds") -> HardNegativeMiner | None:
    """The miner of a resumed run with the counts of its checkpoint (``infos["progress"]["mining"]``); None without
    mining state, or when the state counts other items (it says so). ``drawn`` names what the counts draw, for
    the message."""
    if state is None:
        return None
    miner = HardNegativeMiner(num_items, cfg)
    try:
        miner.load_state_dict(state)
    except ValueError as err:
        print(f"[mining] not resuming the checkpoint's counts ({err}): mining starts again from uniform")
        return None
    print(f"[mining] resumed the checkpoint's counts: {drawn} drawn from them from the first iteration")
    return miner


def _no_zero(p: np.ndarray) -> np.ndarray:
    """Sampling without replacement needs enough nonzero probabilities: blend in a little uniform mass."""
    q = 0.95 * p + 0.05 / len(p)
    return q / q.sum()


def failures_from_summary(per_object: dict, metric: str = "succ_grasp") -> tuple[np.ndarray, np.ndarray]:
    """Failures and episode counts per object from ``MetricsAggregator.summary().per_object``."""
    stats = per_object[metric]
    mean = stats.mean.detach().cpu().numpy().astype(np.float64)
    count = stats.count.detach().cpu().numpy().astype(np.float64)
    return np.where(count > 0, count * (1.0 - np.nan_to_num(mean)), 0.0), count
