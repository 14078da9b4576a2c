"""Ship a grasp training state as the package's policy: ``assets/policies/grasp_lift.pt`` (what ``play``, ``eval``
and ``omnigrasp demo`` need, no critic or optimizer) and its record, ``grasp_lift.json`` + ``grasp_lift.md``: the
training settings, samples, wall-clock and cards of every GPU call (``checkpoints/<run>/calls.jsonl``), and the
evaluation tables of ``omnigrasp eval --repeats 10`` on the plain start (one per ``--eval``, each with its command).
A run started from another run's state (``train_grasp.sh FROM=``) names it with ``--parent``: its calls come first.

    python benchmarks/ship_policy.py checkpoints/grasp_lift8 --eval runs/eval_lift8
    python benchmarks/ship_policy.py checkpoints/grasp_lift_all --parent checkpoints/grasp_lift8 \\
        --eval runs/eval_test --eval-command "omnigrasp eval ... --split test ..." --eval runs/eval_train8 --eval-command ...
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from omnigrasp.rl.ppo import policy_checkpoint

ASSETS = Path(__file__).resolve().parents[1] / "assets"


def _calls(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "calls.jsonl").read_text().splitlines() if line.strip()]


def ship(run: Path, evals: list[tuple[Path, str]], target: Path, notes: list[str] = (), parent: Path | None = None) -> dict:
    """Write ``target`` (the policy of ``run``'s state) and its record; ``evals``: (eval folder, its command) pairs."""
    state = run / "state.pt"
    data = torch.load(state, map_location="cpu", weights_only=False)
    cfg = data["infos"]["omnigrasp"]
    progress = data["infos"].get("progress") or {}
    calls = (_calls(parent) if parent is not None else []) + _calls(run)
    results = [json.loads((d / "results.json").read_text()) for d, _ in evals]
    policy_checkpoint(state, target)
    env, ppo = cfg["env"], cfg["ppo"]
    record = {
        "file": target.name,
        "shipped": time.strftime("%Y-%m-%d"),
        "iterations": int(data["iter"]) + 1,
        "samples": int(progress.get("samples", 0)),
        "training_wall_s": round(float(progress.get("wall_s", 0.0)), 1),
        "calls": calls,
        "task": {k: env[k] for k in ("objects", "split", "max_objects", "protocol", "terminate_distance", "num_envs")},
        "start": env["start"],
        "action": env["action"],
        "contacts": {k: env["scene"][k] for k in ("cone", "impratio", "iterations", "ls_iterations", "substeps")},
        "network": {k: ppo[k] for k in ("mlp_hidden_dims", "critic_hidden_dims", "init_std", "learning_rate",
                                        "desired_kl", "num_steps_per_env")},
        "parent": str(parent) if parent is not None else None,
        "evals": [{"command": c, "results": r} for (_, c), r in zip(evals, results)],
        "bytes": target.stat().st_size,
    }
    target.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n")
    objects = "every object" if env["max_objects"] is None else f"first {env['max_objects']} objects"
    md = [
        f"# {target.name}",
        "",
        f"The shipped grasp policy since {record['shipped']}: the training state `{run}/state.pt` after "
        f"{record['iterations']} PPO iterations ({record['samples'] / 1e6:.1f} M samples, "
        f"{record['training_wall_s'] / 60:.1f} min of training in {len(calls)} GPU calls), without its critic and "
        f"optimizer ({record['bytes'] / 1e6:.1f} MB). Settings and calls in full: `{target.with_suffix('.json').name}`; "
        "the curves: `checkpoints/" + run.name + "/curves.png`"
        + (f" (continuing `{parent}`, whose curves are `{parent}/curves.png`)." if parent is not None else "."),
        "",
        f"- Task: {env['objects']} {env['split']}, {objects}, {env['protocol']} protocol, "
        f"{env['num_envs']} worlds, training episodes end {env['terminate_distance']} m off the reference.",
        f"- Starts: {env['start']['pregrasp_share']:.0%} along the reach to a pre-grasp (progress "
        f"{env['start']['reach_progress'][0]}–{env['start']['reach_progress'][1]}), the rest standing.",
        f"- Actions: {env['action']['mode']} joint targets (body / arm / finger steps {env['action']['step_body']} / "
        f"{env['action']['step_arm']} / {env['action']['step_finger']} rad) with the hand synergies; MLP actor "
        f"{ppo['mlp_hidden_dims']}, critic {ppo['critic_hidden_dims']}, σ {ppo['init_std']}.",
        f"- Contacts: {env['scene']['cone']} cones, impratio {env['scene']['impratio']}.",
        *[f"- {n}" for n in notes],
        "",
        "| call | device | commit | iterations | samples after |",
        "|---|---|---|---|---:|",
    ]
    for c in calls:
        md.append(f"| {c['date']} | {c['device'].split(',')[0]} | {c['commit']} | {c['iterations'][0]}–"
                  f"{c['iterations'][1]} | {c['samples_total'] / 1e6:.1f} M |")
    for eval_dir, command in evals:
        md += ["", f"Evaluation (`{command}`), plain start:", "", (eval_dir / "results.md").read_text().strip(), ""]
    target.with_suffix(".md").write_text("\n".join(md))
    return record


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="checkpoints/<run> with state.pt and calls.jsonl")
    p.add_argument("--eval", type=Path, action="append", required=True,
                   help="folder of an `omnigrasp eval` of the state (results.json/md); repeat for several")
    p.add_argument("--eval-command", action="append", default=[],
                   help="the command of each --eval, in the same order")
    p.add_argument("--parent", type=Path, default=None, help="checkpoints/<run> the run started from (FROM=)")
    p.add_argument("--note", action="append", default=[], help="a line for the record (e.g. how earlier calls differed)")
    p.add_argument("--target", type=Path, default=ASSETS / "policies" / "grasp_lift.pt")
    args = p.parse_args(argv)
    if len(args.eval_command) != len(args.eval):
        p.error(f"{len(args.eval)} --eval folders but {len(args.eval_command)} --eval-command: give one command per folder")
    record = ship(args.run, list(zip(args.eval, args.eval_command)), args.target, args.note, args.parent)
    print(f"wrote {args.target} ({record['bytes'] / 1e6:.1f} MB) and its record")


if __name__ == "__main__":
    main()
