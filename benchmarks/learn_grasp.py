"""Learning evidence: a time-boxed grasp training run on a handful of procedural objects, with its curves.

    python -m benchmarks.learn_grasp --device cuda:0 --envs 4096 --objects 8 --minutes 8 --out DIR

Writes DIR/curve.jsonl (one line per iteration, flushed as it goes), DIR/curve.png and DIR/summary.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from omnigrasp.rl.ppo import Curve, extras_mean, on_ppo_iteration, ppo_state

CURVE_KEYS = ("/reward/total", "/metrics/succ_grasp", "/metrics/succ_traj", "/task/contact_rate", "/metrics/episodes",
              "/health/max_body_speed", "/health/max_abs_reward")


def run(args) -> dict:
    from omnigrasp.motion_prior import action_decoder_for
    from omnigrasp.objects import load_objects
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, grasp_training_runner
    from omnigrasp.rl.ppo import PPOCfg

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    objects = load_objects("procedural", "train", limit=args.objects, device=args.device)
    env_cfg = GraspEnvCfg(num_envs=args.envs, device=args.device, protocol=args.protocol, seed=args.seed)
    env = GraspEnv(env_cfg, objects=objects, action_decoder=action_decoder_for(args.action, None, args.device))
    ppo = PPOCfg(num_steps_per_env=args.horizon, save_interval=10**9, logger="jsonl")
    runner = grasp_training_runner(env, ppo, log_dir=out / "tb")
    curve = Curve(out / "curve.jsonl", fresh=True)
    records = curve.records
    t_start = time.perf_counter()

    def record(kw: dict) -> None:
        rec = {
            "iteration": kw["it"],
            "wall_s": time.perf_counter() - t_start,
            "samples": (kw["it"] + 1) * args.envs * args.horizon,
            "iteration_s": kw["collect_time"] + kw["learn_time"],
            "mean_episode_reward": (sum(runner.logger.rewbuffer) / len(runner.logger.rewbuffer))
            if runner.logger.rewbuffer
            else None,
            **ppo_state(kw, runner.alg.storage, runner.alg.actor.obs_normalizer),
        }
        for key in CURVE_KEYS:
            rec[key] = extras_mean(runner.logger.ep_extras, key)
        curve.add(rec)

    on_ppo_iteration(runner, record)
    iterations = 0
    while time.perf_counter() - t_start < 60 * args.minutes:
        runner.learn(args.chunk)
        runner.current_learning_iteration += 1  # learn() leaves it at its last, finished iteration
        iterations += args.chunk
    runner.save(str(out / "model_final.pt"))
    summary = {
        "device": torch.cuda.get_device_name() if torch.cuda.is_available() and args.device.startswith("cuda") else "cpu",
        "envs": args.envs,
        "objects": [o.name for o in objects],
        "protocol": args.protocol,
        "action": args.action,
        "iterations": len(records),
        "wall_s": time.perf_counter() - t_start,
        "samples": len(records) * args.envs * args.horizon,
        "first": records[0] if records else None,
        "last": records[-1] if records else None,
        "object_metrics": env.object_metrics(),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    try:
        plot(records, out / "curve.png", title=f"grasp training, {args.envs} envs, {len(objects)} objects ({args.protocol})")
    except ImportError:
        print("matplotlib missing: plot later with python -m benchmarks.learn_grasp --plot DIR")
    return summary


def plot(records: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    x = [r["samples"] / 1e6 for r in records]
    for ax, key, label in (
        (axes[0], "/reward/total", "mean step reward"),
        (axes[1], "/metrics/succ_grasp", "Succ_grasp (finished episodes)"),
        (axes[2], "/task/contact_rate", "hand-object contact rate"),
    ):
        ys = [r.get(key) for r in records]
        ax.plot([a for a, b in zip(x, ys) if b is not None], [b for b in ys if b is not None])
        ax.set_xlabel("samples [M]")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--envs", type=int, default=4)
    p.add_argument("--objects", type=int, default=8)
    p.add_argument("--protocol", default="lift", choices=["lift", "generated"])
    p.add_argument("--action", default="joint", choices=["joint", "latent"],
                   help="action space (latent: through the shipped motion prior; default joint)")
    p.add_argument("--horizon", type=int, default=32)
    p.add_argument("--minutes", type=float, default=1.0)
    p.add_argument("--chunk", type=int, default=5, help="iterations per learn() call between time checks")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/learn_grasp")
    p.add_argument("--plot", metavar="DIR", help="only draw DIR/curve.png from DIR/curve.jsonl")
    args = p.parse_args()
    if args.plot:
        d = Path(args.plot)
        records = [json.loads(line) for line in (d / "curve.jsonl").read_text().splitlines()]
        s = json.loads((d / "summary.json").read_text()) if (d / "summary.json").is_file() else {}
        title = f"grasp training, {s.get('envs', '?')} envs, {len(s.get('objects', []))} objects ({s.get('protocol', '')})"
        plot(records, d / "curve.png", title=title)
        return
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    summary = run(args)
    print(json.dumps({k: v for k, v in summary.items() if k != "object_metrics"}, indent=2))


if __name__ == "__main__":
    main()
