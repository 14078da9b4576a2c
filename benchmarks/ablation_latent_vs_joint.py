"""The paper's ablation R1 vs R6 at equal wall-clock, on the current training recipe: grasp training with PULSE-X
latent actions (48-d, the frozen decoder + prior) against PPO straight on the PD targets, in the two joint mappings
(``delta``, the default: targets move by step·a; ``absolute``, the authors': target = scale·a). Same objects, same
seed, same budget, the training defaults of ``omnigrasp train grasp`` (``train_grasp_env_cfg()``, ``PPOCfg()``).

    python -m benchmarks.ablation_latent_vs_joint --device cuda:0 --envs 4096 --objects 8 --minutes 16 --out DIR
    python -m benchmarks.ablation_latent_vs_joint --device cpu --envs 2 --objects 1 --minutes 0.5 --horizon 4 \
        --small-net --out DIR

Each mode gets ``--minutes / 2`` of training time (env construction not counted), whatever the number of modes.
PPO's adaptive rate steers a KL that sums over the action's dimensions, so each mode's ``desired_kl`` is the default's
per action times its own action count (the delta mode's 155 at ``PPOCfg.desired_kl``; docs/grasping.md, "Action
authority"). Writes, flushed as it goes, DIR/curves.jsonl (one record per iteration: mode, wall time, samples, mean
step reward, Succ_grasp, Succ_traj, contact rate, rsl-rl's rollout and update times), DIR/curves.png (every mode in
the file), DIR/summary.json (last values of the modes of this run) and DIR/<mode>/model_last.pt.

A mode run again starts afresh and replaces its records; the other modes' records stay, so the arms can run in
separate processes (one per device call). ``--resume`` continues each mode from its ``model_last.pt`` instead,
for another ``--minutes / 2``, its wall clock and iterations carried on: a longer arm over several calls.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
import warp as wp

from benchmarks.env import ppo_overrides
from omnigrasp.rl.ppo import Curve, extras_mean, on_ppo_iteration, ppo_state

MODES = ("latent", "delta", "absolute")
DELTA_ACTIONS = 155
"""Actions of the delta joint mode (153 PD targets + one closure synergy per hand): the count ``desired_kl`` is for."""

KEYS = {
    "reward": "/reward/total",
    "succ_grasp": "/metrics/succ_grasp",
    "succ_traj": "/metrics/succ_traj",
    "contact_rate": "/task/contact_rate",
    "episodes": "/metrics/episodes",
    "max_body_speed": "/health/max_body_speed",
    "max_abs_reward": "/health/max_abs_reward",
}


def train_mode(mode: str, args, objects, curve_path: Path) -> dict:
    """Train one action space for half the budget; returns its record list and timings."""
    from omnigrasp.motion_prior import latent_action_decoder
    from omnigrasp.rl import JointActionCfg
    from omnigrasp.rl.grasp import GraspEnv, grasp_training_runner, train_grasp_env_cfg
    from omnigrasp.rl.ppo import SMALL_NETWORK, PPOCfg
    from omnigrasp.sim import SceneCfg

    t_build = time.perf_counter()
    decoder = latent_action_decoder(args.prior, device=args.device) if mode == "latent" else None
    scene = SceneCfg(on_overflow="raise" if args.strict_overflow else "warn")
    action = JointActionCfg(mode="absolute" if mode == "absolute" else "delta")
    env_cfg = train_grasp_env_cfg(num_envs=args.envs, device=args.device, protocol=args.protocol, seed=args.seed,
                                  scene=scene, action=action)
    env = GraspEnv(env_cfg, objects=objects, action_decoder=decoder)
    net = SMALL_NETWORK if args.small_net else {}
    kl = args.ppo.get("desired_kl", PPOCfg.desired_kl) * env.num_actions / DELTA_ACTIONS
    ppo = PPOCfg(num_steps_per_env=args.horizon, save_interval=10**9, logger="jsonl", **net,
                 **{**args.ppo, "desired_kl": kl})
    torch.manual_seed(args.seed)
    checkpoint = Path(args.out) / mode / "model_last.pt"
    kept = read_records(curve_path)
    earlier = [r for r in kept if r["mode"] == mode] if args.resume else []
    if not args.resume:  # a fresh arm replaces this mode's earlier records
        write_records(curve_path, [r for r in kept if r["mode"] != mode])
    runner = grasp_training_runner(env, ppo, log_dir=Path(args.out) / mode)
    if args.resume:
        runner.load(str(checkpoint), map_location=args.device)
        runner.current_learning_iteration += 1  # the checkpoint's iteration is done
    build_s = time.perf_counter() - t_build
    curve = Curve(curve_path, mode=mode)
    records = curve.records
    wall0 = earlier[-1]["wall_s"] if earlier else 0.0
    t0 = time.perf_counter()

    def record(kw: dict) -> None:
        ex = runner.logger.ep_extras
        curve.add({
            "iteration": kw["it"],
            "wall_s": wall0 + time.perf_counter() - t0,
            "samples": (kw["it"] + 1) * args.envs * args.horizon,
            "rollout_s": kw["collect_time"],  # rsl-rl's host-timed rollout and update of the iteration
            "update_s": kw["learn_time"],
            **{name: extras_mean(ex, key) for name, key in KEYS.items()},
            **ppo_state(kw, runner.alg.storage, runner.alg.actor.obs_normalizer),
        })

    on_ppo_iteration(runner, record)
    budget = 60.0 * args.minutes / 2
    while not records or time.perf_counter() - t0 < budget:
        runner.learn(args.chunk)
        runner.current_learning_iteration += 1  # learn() leaves it at its last, finished iteration
        for end_of_chunk in checkpoint.parent.glob("model_[0-9]*.pt"):  # learn() saves one per call: keep none
            end_of_chunk.unlink()
    runner.current_learning_iteration -= 1  # saved as its last finished iteration, as rsl-rl's own checkpoints
    runner.save(str(checkpoint))
    every = earlier + records
    return {
        "mode": mode,
        "num_actions": env.num_actions,
        "desired_kl": kl,
        "build_s": build_s,
        "train_s": time.perf_counter() - t0,
        "resumed_from_iteration": earlier[-1]["iteration"] if earlier else None,
        "iterations": len(every),
        "samples": len(every) * args.envs * args.horizon,
        "wall_s": every[-1]["wall_s"] if every else 0.0,
        "prior": str(args.prior or "shipped default") if mode == "latent" else None,
        "last": every[-1] if every else None,
        "records": every,
    }


def all_modes(curve_path: Path, results: list[dict]) -> list[dict]:
    """Every mode of the curves file as plot input (this run's results, then modes of earlier runs)."""
    ran = {r["mode"] for r in results}
    rest: dict[str, list[dict]] = {}
    for r in read_records(curve_path):
        if r["mode"] not in ran:
            rest.setdefault(r["mode"], []).append(r)
    actions = {"latent": 48, "delta": DELTA_ACTIONS, "absolute": 153, "joint": 153}  # "joint": records before 2026-12-25
    return results + [{"mode": m, "num_actions": actions.get(m, "?"), "records": recs} for m, recs in rest.items()]


def read_records(path: Path) -> list[dict]:
    """The records of a curves file (none if it does not exist)."""
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []


def write_records(path: Path, records: list[dict]) -> None:
    path.write_text("".join(json.dumps(r) + "\n" for r in records))


def plot(results: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(18, 7.6))
    for ax, key, label, log in (
        (axes[0, 0], "reward", "mean step reward", False),
        (axes[0, 1], "contact_rate", "hand-object contact (fraction of steps)", False),
        (axes[0, 2], "succ_grasp", "Succ_grasp (finished episodes)", False),
        (axes[0, 3], "succ_traj", "Succ_traj (finished episodes)", False),
        # how far each update moved the policy (HostLightPPO's diagnostics) and the rate that moved it
        (axes[1, 0], "approx_kl", "approx. KL per update", True),
        (axes[1, 1], "clip_fraction", "fraction of samples outside the clip", False),
        (axes[1, 2], "surrogate_loss", "surrogate loss", False),
        (axes[1, 3], "learning_rate", "learning rate", True),
    ):
        for res in results:
            pts = [(r["wall_s"] / 60, r[key]) for r in res["records"] if r.get(key) is not None]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=".", label=f"{res['mode']} ({res['num_actions']}-d)")
        ax.set_xlabel("training wall time [min]")
        ax.set_title(label)
        ax.set_yscale("log" if log else "linear")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--envs", type=int, default=4096)
    p.add_argument("--objects", type=int, default=8, help="first N objects of the procedural train split")
    p.add_argument("--protocol", default="lift", choices=["lift", "generated"])
    p.add_argument("--minutes", type=float, default=10.0, help="total training time, split equally between the modes")
    p.add_argument("--horizon", type=int, default=32)
    p.add_argument("--chunk", type=int, default=5, help="iterations per learn() call between time checks")
    p.add_argument("--prior", default=None, help="prior file for the latent mode (default: the shipped prior)")
    p.add_argument("--small-net", action="store_true", help="a small network (quick CPU runs)")
    p.add_argument("--modes", default="latent,delta,absolute", help=f"comma-separated order of the modes, of {MODES}")
    p.add_argument("--strict-overflow", action="store_true",
                   help="stop on a solver buffer overflow (default: warn; flailing early policies overflow njmax in a few worlds)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true",
                   help="continue each mode from DIR/<mode>/model_last.pt for another --minutes / 2")
    p.add_argument("--ppo", default="", metavar="FIELD=VALUE[,FIELD=VALUE]",
                   help="PPOCfg fields changed for every mode (e.g. schedule=fixed,learning_rate=2e-5; values in YAML)")
    p.add_argument("--out", default="runs/ablation_latent_vs_joint")
    args = p.parse_args()
    args.ppo = ppo_overrides(args.ppo, "--ppo")  # a bad field fails before any build
    wp.config.quiet = True
    from omnigrasp.objects import load_objects

    modes = args.modes.split(",")
    for mode in modes:
        if mode not in MODES:
            hint = " (the joint mode is now named for its mapping: delta or absolute)" if mode == "joint" else ""
            raise SystemExit(f"--modes: unknown mode {mode!r}{hint}; use a comma-separated list of {', '.join(MODES)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    curve_path = out / "curves.jsonl"
    for mode in modes:
        if args.resume and not (out / mode / "model_last.pt").is_file():
            raise SystemExit(f"--resume: {out / mode / 'model_last.pt'} does not exist; run mode {mode!r} once without --resume")
    objects = load_objects("procedural", "train", limit=args.objects, device=args.device)
    device = torch.cuda.get_device_name() if args.device.startswith("cuda") else "cpu"
    title = f"latent vs joint actions ({', '.join(modes)}), {args.envs} envs, {len(objects)} objects ({args.protocol}), {device}"
    results = []
    for mode in modes:
        results.append(train_mode(mode, args, objects, curve_path))
        plot(all_modes(curve_path, results), out / "curves.png", title)
    summary = {
        "device": device,
        "envs": args.envs,
        "objects": [o.name for o in objects],
        "protocol": args.protocol,
        "minutes_per_mode": args.minutes / 2,
        "ppo_overrides": args.ppo,
        "modes": {r["mode"]: {k: v for k, v in r.items() if k != "records"} for r in results},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
