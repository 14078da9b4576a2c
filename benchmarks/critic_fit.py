"""How well a PPO critic fits the returns of its own rollouts: mean value against mean return, explained variance.

    python -m benchmarks.critic_fit imitation --critic rsl --iterations 15    # rsl-rl's raw, ±0.2-clipped value loss
    python -m benchmarks.critic_fit imitation --critic phc --iterations 15    # PHC's normalised, unclipped one
    python -m benchmarks.critic_fit grasp --state checkpoints/grasp_gen_all/state.pt --protocol generated --pace 0.25

``imitation``: a fresh PHC-X run (``--worlds`` worlds, ``--clips`` procedural clips, the bounded network, 10
behaviour-cloning iterations, then ``--iterations`` PPO iterations of 32 steps). ``grasp``: a trained grasp state
resumed for ``--iterations`` iterations on ``--worlds`` worlds of the first training objects. Before each PPO update
the rollout's values and returns are read (one JSON line per iteration; ``--json`` writes them all).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def critic_fit_records(records: list[dict]):
    """While open, every PPO update first appends the rollout's critic fit to ``records`` (and prints it)."""
    import torch

    from omnigrasp.rl.ppo import update as ppo_update

    original = ppo_update.HostLightPPO.update

    def update(self):
        st = self.storage
        v, r = st.values.flatten(), st.returns.flatten()
        record = {"value_mean": float(v.mean()), "return_mean": float(r.mean()), "return_std": float(r.std()),
                  "explained_variance": float(1.0 - torch.var(r - v) / torch.var(r).clamp_min(1e-8)),
                  "value_rmse": float((r - v).pow(2).mean().sqrt()), "reward_mean": float(st.rewards.mean())}
        out = original(self)
        records.append({"iteration": len(records), **record, "value_loss": float(out["value"])})
        print(json.dumps({k: round(x, 4) for k, x in records[-1].items()}), flush=True)
        return out

    ppo_update.HostLightPPO.update = update
    try:
        yield records
    finally:
        ppo_update.HostLightPPO.update = original


def imitation_fit(critic: str, *, iterations: int, worlds: int, clips: int, run_dir: str) -> list[dict]:
    """A fresh PHC-X run with rsl-rl's critic form (``"rsl"``) or PHC's (``"phc"``); the per-iteration fit."""
    from omnigrasp.motion_prior.training import ImitationTrainCfg, bounded_imitation_ppo_cfg, train_imitation
    from omnigrasp.rl.imitation import ImitationEnvCfg

    ppo = bounded_imitation_ppo_cfg(num_steps_per_env=32, logger="jsonl", save_interval=1000,
                                    value_normalization=critic == "phc", clip_value_loss=critic != "phc")
    env = ImitationEnvCfg(num_envs=worlds, device="cpu", procedural_clips=clips, seed=0)
    cfg = ImitationTrainCfg(env=env, ppo=ppo, max_iterations=iterations, run_dir=run_dir, bc_iterations=10)
    with critic_fit_records([]) as records:
        train_imitation(cfg)
    return records


def grasp_fit(state: str, *, protocol: str, pace: float, iterations: int, worlds: int, run_dir: str) -> list[dict]:
    """A trained grasp state resumed on ``worlds`` worlds (one per training object); the per-iteration fit."""
    from omnigrasp.rl.grasp import TrainCfg, train_grasp, train_grasp_env_cfg
    from omnigrasp.rl.grasp.trajectories import generator_trajectory_cfg
    from omnigrasp.rl.ppo import PPOCfg

    env = train_grasp_env_cfg()
    env.num_envs, env.device, env.protocol, env.max_objects = worlds, "cpu", protocol, worlds
    if protocol == "generated":
        env.trajectory = generator_trajectory_cfg("paper", pace)
    cfg = TrainCfg(env=env, ppo=PPOCfg(logger="jsonl", save_interval=1000), max_iterations=iterations,
                   run_dir=run_dir, resume=state, action="joint")
    with critic_fit_records([]) as records:
        train_grasp(cfg)
    return records


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("task", choices=("imitation", "grasp"))
    p.add_argument("--critic", choices=("rsl", "phc"), default="phc", help="imitation: the critic's form")
    p.add_argument("--state", help="grasp: the training state to resume")
    p.add_argument("--protocol", default="generated", help="grasp: the reference trajectories")
    p.add_argument("--pace", type=float, default=0.25, help="grasp: pace of the generated paths")
    p.add_argument("--iterations", type=int, default=None, help="PPO iterations (imitation 15, grasp 4)")
    p.add_argument("--worlds", type=int, default=None, help="worlds (imitation 32, grasp 16)")
    p.add_argument("--clips", type=int, default=16, help="imitation: procedural clips")
    p.add_argument("--run-dir", default=None, help="the runs' folders go below it (default: a new temporary folder)")
    p.add_argument("--json", default=None, help="also write the records to this file")
    args = p.parse_args(argv)
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    root = args.run_dir or tempfile.mkdtemp(prefix="critic_fit_")
    t = time.perf_counter()
    if args.task == "imitation":
        records = imitation_fit(args.critic, iterations=args.iterations or 15, worlds=args.worlds or 32,
                                clips=args.clips, run_dir=f"{root}/imitation_{args.critic}")
    else:
        if not args.state:
            p.error("grasp needs --state (a grasp training state, e.g. checkpoints/grasp_gen_all/state.pt)")
        records = grasp_fit(args.state, protocol=args.protocol, pace=args.pace, iterations=args.iterations or 4,
                            worlds=args.worlds or 16, run_dir=f"{root}/grasp")
    print(f"{len(records)} iterations in {time.perf_counter() - t:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
