"""The whole motion-prior pipeline in one time budget: PHC-X imitation, its evaluation, PULSE-X distillation,
and the export of a small self-contained prior with a record of how it was made.

    python -m benchmarks.prior_train --device cpu --minutes 9 --out /tmp/prior/pulsex_cpu.pt
    # the shipped assets/priors/pulsex_small.pt (4 minutes on an H200; its record is pulsex_small.md):
    python -m benchmarks.prior_train --device cuda:0 --envs 4096 --clips 200 --minutes 4 --bc-iterations 10 \
        --out assets/priors/pulsex_small.pt --label "GPU prior: 4 minutes on one NVIDIA H200"
    # paper-size networks:
    python -m benchmarks.prior_train --device cuda:0 --envs 4096 --minutes 20 --out /tmp/prior/pulsex_big.pt \
        --clips 400 --imitation-hidden 2048,1536,1024,1024,512,512 --pulse-hidden 3096,2048,1024

Writes OUT (the prior: decoder + prior + proprioception normaliser, ``omnigrasp.pulsex_prior`` format),
OUT.json and OUT.md (the record: data, iterations, samples, wall times, final imitation success / E_mpjpe,
final distillation loss), and the runs under --work (curves.jsonl flushed as it goes, checkpoints).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import time
from pathlib import Path

import torch
import warp as wp

from benchmarks.prior_common import imitation_stage, shortest_clips
from omnigrasp.rl.ppo import Curve


def _dims(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split(","))


def run(args) -> dict:
    from omnigrasp.motion_prior import PulseXCfg
    from omnigrasp.motion_prior.training import (
        DistillCfg,
        ImitationEvalCfg,
        ImitationPPOCfg,
        dagger_memory_iterations,
        evaluate_imitation,
        load_imitation_policy,
        train_distillation,
    )
    from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg, load_motion_lib
    from omnigrasp.rl.ppo import latest_checkpoint

    t_start = time.perf_counter()
    budget = 60.0 * args.minutes
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    curves = work / "curves.jsonl"
    curves.unlink(missing_ok=True)

    # ---- data and env
    lib = load_motion_lib("procedural", device=args.device, procedural_clips=args.clips, seed=args.motion_seed)
    env_cfg = ImitationEnvCfg(
        num_envs=args.envs, device=args.device, seed=args.seed, motions="procedural", procedural_clips=args.clips,
        motion_seed=args.motion_seed,
    )
    env = ImitationEnv(env_cfg, motion_lib=lib)
    setup_s = time.perf_counter() - t_start
    print(f"[prior_train] {lib.clip_count} clips ({lib.total_duration / 60:.1f} min of motion), {args.envs} worlds, "
          f"setup {setup_s:.0f} s")

    # ---- PHC-X
    hidden = _dims(args.imitation_hidden)
    ppo = ImitationPPOCfg(
        num_steps_per_env=args.horizon, mlp_hidden_dims=hidden, save_interval=10**9
    )
    imitation_budget = args.imitation_share * budget - setup_s
    runner, im_info = imitation_stage(
        env, ppo=ppo, run_dir=work / "imitate", budget_s=imitation_budget, bc_iterations=args.bc_iterations,
        curve=Curve(curves, stage="imitation"),
    )
    teacher_ckpt = latest_checkpoint(work / "imitate")

    # ---- its evaluation on the shortest clips
    t_eval = time.perf_counter()
    eval_lib = shortest_clips(lib, args.eval_clips)
    ev = evaluate_imitation(
        lambda e: load_imitation_policy(teacher_ckpt, e), eval_lib, ImitationEvalCfg(device=args.device), progress=False
    )
    eval_s = time.perf_counter() - t_eval
    print(f"[prior_train] PHC-X evaluation on {args.eval_clips} clips: {ev['overall']} ({eval_s:.0f} s)")

    # ---- PULSE-X
    teacher = runner.get_inference_policy(device=args.device)
    ph = _dims(args.pulse_hidden)
    pulse = PulseXCfg(latent_dim=48, encoder_hidden_dims=ph, prior_hidden_dims=ph, decoder_hidden_dims=ph)
    remaining = budget - (time.perf_counter() - t_start) - args.reserve_s
    dcfg = DistillCfg(
        teacher=str(teacher_ckpt), env=env_cfg, pulse=pulse, num_steps_per_env=args.horizon,
        kl_anneal_iterations=args.kl_anneal, max_iterations=10**9, max_wall_s=max(remaining, 1.0), save_interval=10,
        aggregate_iterations=args.aggregate,
        run_dir=str(work / "distill"), seed=args.seed,
    )
    dcurve = Curve(curves, stage="distillation")
    result = train_distillation(dcfg, env=env, teacher=teacher, on_record=dcurve.add)
    last = result.records[-1]

    # ---- how strongly the latent steers the body, on reference states of the data
    from omnigrasp.motion_prior import LatentActionDecoder

    decoder = LatentActionDecoder(torch.load(result.prior_path, weights_only=True), device=args.device)
    states = []
    for _ in range(max(1, 64 // args.envs)):
        env.start_clips(*env.sample_starts())
        states.append(env.get_observations()["policy"][:, : decoder.proprio_dim])
    states = torch.cat(states)
    gen = torch.Generator(device=args.device).manual_seed(0)
    with torch.no_grad():
        sensitivity = decoder.latent_sensitivity(states, 0.36, generator=gen)
        action_rms = float(decoder(states, torch.zeros(len(states), decoder.latent_dim, device=states.device)).square().mean().sqrt())

    # ---- the record and the exported prior
    kinds = collections.Counter(lib.kinds)
    dev_name = torch.cuda.get_device_name() if args.device.startswith("cuda") else f"cpu ({os.cpu_count()} cores visible)"
    record = {
        "label": args.label,
        "created": time.strftime("%Y-%m-%d %H:%M:%S"),
        "command": "python -m benchmarks.prior_train " + " ".join(sys.argv[1:]),
        "device": dev_name,
        "torch_threads": torch.get_num_threads(),
        "data": {
            "motions": "procedural",
            "clips": lib.clip_count,
            "motion_seed": args.motion_seed,
            "total_duration_min": round(lib.total_duration / 60, 2),
            "kinds": dict(sorted(kinds.items())),
        },
        "imitation": {
            "worlds": args.envs,
            "horizon": args.horizon,
            "hidden_dims": list(hidden),
            "learning_rate": ppo.learning_rate,
            "sigma": ppo.init_std,
            **im_info,
            "evaluation": {**ev["overall"], "clip_names": ev["clips"], "wall_s": eval_s},
        },
        "distillation": {
            "worlds": args.envs,
            "horizon": args.horizon,
            "latent_dim": pulse.latent_dim,
            "hidden_dims": list(ph),
            "learning_rate": dcfg.learning_rate,
            "beta": {"min": dcfg.kl_coef_min, "max": dcfg.kl_coef_max, "warm_up_iterations": dcfg.kl_anneal_iterations},
            "action_loss": dcfg.action_loss,
            "max_grad_norm": dcfg.max_grad_norm,
            "iterations": last["iteration"] + 1,
            "samples": last["samples"],
            "wall_s": last["wall_s"],
            "final_loss": last["loss"],
            "final_action_mse": last["action_mse"],
            "final_kl": last["kl"],
            "final_rollout_e_mpjpe_mm": last["e_mpjpe_mm"],
            "final_rollout_success_rate": last["success_rate"],
            "aggregate_iterations": dagger_memory_iterations(dcfg, env.num_envs),
            "latent_sensitivity": sensitivity,
            "action_rms_at_prior_mean": action_rms,
        },
    }
    record["wall_s_total"] = time.perf_counter() - t_start
    data = torch.load(result.prior_path, weights_only=True)
    data["training"] = record
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(data, out)
    record["file_mb"] = round(out.stat().st_size / 2**20, 2)
    out.with_suffix(".json").write_text(json.dumps(record, indent=2))
    out.with_suffix(".md").write_text(record_markdown(record, out.name))
    print(f"[prior_train] wrote {out} ({record['file_mb']} MB), {out.with_suffix('.json')}, {out.with_suffix('.md')} "
          f"in {record['wall_s_total'] / 60:.1f} min")
    return record


def _f(x, digits=1) -> str:
    return "n/a" if x is None else f"{x:.{digits}f}"


def record_markdown(r: dict, name: str) -> str:
    """A human-readable version of the training record."""
    im, ev, di = r["imitation"], r["imitation"]["evaluation"], r["distillation"]
    succ = "n/a" if ev.get("success") is None else f"{100 * ev['success']:.0f}%"
    return f"""# {name}

**{r['label']}**

Made by `{r['command']}` on {r['device']} ({r['torch_threads']} torch threads), {r['created']}, in
{r['wall_s_total'] / 60:.1f} min. File: {r.get('file_mb', '?')} MB, format `omnigrasp.pulsex_prior` v1
(decoder + prior + proprioception normaliser; `omnigrasp.motion_prior.latent_action_decoder`).

## Data
Procedural dexterous motion set: {r['data']['clips']} clips, {r['data']['total_duration_min']} min (seed {r['data']['motion_seed']}),
kinds {r['data']['kinds']}.

## PHC-X (imitation)
{im['worlds']} worlds, horizon {im['horizon']}, MLP {im['hidden_dims']}, lr {im['learning_rate']}, σ {im['sigma']}.
Behaviour-cloning warm start: {im['bc_iterations']} iterations (final action MSE {_f(im['bc_final_action_mse'], 4)}),
then PPO: {im['ppo_iterations']} iterations. {im['samples']} samples in {im['wall_s'] / 60:.1f} min.

Evaluation on the {ev["clips"]} shortest clips (each played once from its first frame; success = mean body
distance never above 0.5 m): success {succ}, E_g-mpjpe {_f(ev.get('e_g_mpjpe_all'))} mm,
E_mpjpe {_f(ev.get('e_mpjpe_all'))} mm, E_acc {_f(ev.get('e_acc_all'))} mm/frame², E_vel {_f(ev.get('e_vel_all'))} mm/frame
(errors over all evaluated clips).

## PULSE-X (distillation)
{di['worlds']} worlds, horizon {di['horizon']}, latent {di['latent_dim']}, MLPs {di['hidden_dims']}, lr {di['learning_rate']},
β {di['beta']['min']} → {di['beta']['max']} over {di['beta']['warm_up_iterations']} iterations,
action loss "{di.get('action_loss', 'mse')}" (`DistillCfg.action_loss`), gradient clip {di.get('max_grad_norm', 50.0)}.
{di['iterations']} iterations, {di['samples']} samples in {di['wall_s'] / 60:.1f} min.
Final loss {_f(di['final_loss'], 4)} (action MSE {_f(di['final_action_mse'], 4)}, KL {_f(di['final_kl'], 3)});
student rollout E_mpjpe {_f(di['final_rollout_e_mpjpe_mm'])} mm. DAgger memory: the last {di['aggregate_iterations']} iterations.
Latent sensitivity (mean |Δa| for a latent step of σ 0.36, the grasp policy's σ, on 64 reference states):
{_f(di['latent_sensitivity'], 4)} against an action RMS of {_f(di['action_rms_at_prior_mean'], 4)} at the prior mean
(normalised action units; ×π ≈ rad for body joints).

Curves: the run's `curves.jsonl` (imitation and distillation records per iteration).
"""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--minutes", type=float, default=9.0, help="total wall-clock budget")
    p.add_argument("--out", default="assets/priors/pulsex_small.pt")
    p.add_argument("--work", default="runs/prior_train", help="folder of the imitation and distillation runs")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--clips", type=int, default=32, help="clips of the procedural set")
    p.add_argument("--motion-seed", type=int, default=0)
    p.add_argument("--horizon", type=int, default=16)
    p.add_argument("--imitation-share", type=float, default=0.5, help="fraction of the budget for PHC-X (incl. setup)")
    p.add_argument("--bc-iterations", type=int, default=8, help="behaviour-cloning warm-start iterations of PHC-X")
    p.add_argument("--imitation-hidden", default="256,256,128")
    p.add_argument("--pulse-hidden", default="512,512")
    p.add_argument("--kl-anneal", type=int, default=20, help="iterations of the β warm-up")
    p.add_argument("--aggregate", type=int, default=1000, help="DAgger memory: rollouts of the last N iterations")
    p.add_argument("--eval-clips", type=int, default=2, help="shortest clips the PHC-X evaluation plays")
    p.add_argument("--reserve-s", type=float, default=15.0, help="seconds kept for the export at the end")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--label",
        default="CPU-budget prior: trained for a few minutes on 2 shared CPU cores; a working file for tests and "
        "demos, far from the paper's prior; replace it with a GPU-trained one (see the command above with --device cuda:0)",
    )
    p.add_argument("--threads", type=int, default=None,
                   help="torch CPU threads (default: 1 on --device cpu, where a second thread on 2 shared cores "
                        "made the network updates 4x slower; torch's default otherwise)")
    args = p.parse_args()
    threads = args.threads or (1 if args.device == "cpu" else None)
    if threads:
        torch.set_num_threads(threads)
    wp.config.quiet = True
    run(args)


if __name__ == "__main__":
    main()
