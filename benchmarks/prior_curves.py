"""Learning curves of the motion prior in one time budget: PHC-X imitation (reward, success of finished
episodes, E_mpjpe) then PULSE-X distillation (action MSE, KL, rollout E_mpjpe), with evaluations over clips.

    python -m benchmarks.prior_curves --device cuda:0 --minutes 8 --out DIR
    python -m benchmarks.prior_curves --device cpu --minutes 1 --envs 2 --clips 4 --horizon 4 --small --out DIR

Writes, flushed as it goes: DIR/curves.jsonl (one record per iteration of either stage), DIR/curves.png
(redrawn after every chunk), DIR/imitation_eval.json (PHC-X over the shortest clips), and at the end
DIR/pulsex_eval.json, DIR/summary.json and DIR/prior.pt (the distilled prior).
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import torch
import warp as wp

from benchmarks.prior_common import imitation_stage, plot_curves, shortest_clips
from omnigrasp.rl.ppo import Curve


def run(args) -> dict:
    from omnigrasp.motion_prior import PulseXCfg
    from omnigrasp.motion_prior.training import (
        PHC_X_HIDDEN_DIMS,
        DistillCfg,
        ImitationEvalCfg,
        ImitationPPOCfg,
        evaluate_imitation,
        load_imitation_policy,
        pulsex_policy,
        train_distillation,
    )
    from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg, load_motion_lib
    from omnigrasp.rl.ppo import latest_checkpoint

    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "curves.jsonl").unlink(missing_ok=True)
    budget = 60.0 * args.minutes
    device = torch.cuda.get_device_name() if args.device.startswith("cuda") else "cpu"
    title = f"motion prior, {args.envs} worlds, {args.clips} clips, {device}"

    lib = load_motion_lib("procedural", device=args.device, procedural_clips=args.clips, seed=args.motion_seed)
    env_cfg = ImitationEnvCfg(num_envs=args.envs, device=args.device, seed=args.seed, procedural_clips=args.clips,
                              motion_seed=args.motion_seed)
    env = ImitationEnv(env_cfg, motion_lib=lib)
    setup_s = time.perf_counter() - t_start
    print(f"[prior_curves] {lib.clip_count} clips, {args.envs} worlds on {device}: setup {setup_s:.0f} s", flush=True)

    im_curve = Curve(out / "curves.jsonl", stage="imitation")
    di_curve = Curve(out / "curves.jsonl", stage="distillation")

    def redraw() -> None:
        plot_curves(im_curve.records + di_curve.records, out / "curves.png", title)

    hidden = (256, 256, 128) if args.small else PHC_X_HIDDEN_DIMS
    ppo = ImitationPPOCfg(num_steps_per_env=args.horizon, mlp_hidden_dims=hidden,
                          save_interval=10**9)
    runner, im_info = imitation_stage(
        env, ppo=ppo, run_dir=out / "imitate", budget_s=args.imitation_share * budget - setup_s,
        bc_iterations=args.bc_iterations, curve=im_curve, chunk=args.chunk, on_chunk=redraw,
    )
    teacher_ckpt = latest_checkpoint(out / "imitate")
    eval_lib = shortest_clips(lib, args.eval_clips)
    eval_cfg = ImitationEvalCfg(device=args.device)
    t = time.perf_counter()
    im_eval = evaluate_imitation(lambda e: load_imitation_policy(teacher_ckpt, e), eval_lib, eval_cfg, progress=False)
    im_eval["wall_s"] = time.perf_counter() - t
    (out / "imitation_eval.json").write_text(json.dumps(im_eval, indent=2))
    print(f"[prior_curves] PHC-X over {args.eval_clips} clips: {im_eval['overall']}")

    ph = (256, 256) if args.small else (3096, 2048, 1024)
    pulse = PulseXCfg(latent_dim=48, encoder_hidden_dims=ph, prior_hidden_dims=ph, decoder_hidden_dims=ph)
    reserve = args.reserve_s
    dcfg = DistillCfg(
        teacher=str(teacher_ckpt), env=env_cfg, pulse=pulse, num_steps_per_env=args.horizon,
        kl_anneal_iterations=args.kl_anneal, max_iterations=10**9, save_interval=10, run_dir=str(out / "distill"),
        max_wall_s=max(1.0, budget - (time.perf_counter() - t_start) - reserve), seed=args.seed,
        aggregate_iterations=args.aggregate,
    )

    def on_record(rec: dict) -> None:
        di_curve.add(rec)
        if len(di_curve.records) % args.chunk == 0:
            redraw()

    result = train_distillation(dcfg, env=env, teacher=runner.get_inference_policy(device=args.device),
                                on_record=on_record)
    shutil.copyfile(result.prior_path, out / "prior.pt")
    t = time.perf_counter()
    pulse_eval = evaluate_imitation(lambda e: pulsex_policy(result.model), eval_lib, eval_cfg, progress=False)
    pulse_eval["wall_s"] = time.perf_counter() - t
    (out / "pulsex_eval.json").write_text(json.dumps(pulse_eval, indent=2))
    redraw()
    from omnigrasp.motion_prior import latent_action_decoder

    decoder = latent_action_decoder(out / "prior.pt", device=args.device)
    env.start_clips(*env.sample_starts())
    with torch.no_grad():
        sensitivity = decoder.latent_sensitivity(env.get_observations()["policy"][:, : decoder.proprio_dim])
    summary = {
        "device": device,
        "envs": args.envs,
        "clips": lib.clip_count,
        "motion_min": lib.total_duration / 60,
        "setup_s": setup_s,
        "imitation": im_info,
        "imitation_eval": im_eval["overall"],
        "distillation": {"iterations": len(result.records), "last": result.records[-1] if result.records else None},
        "pulsex_eval": pulse_eval["overall"],
        "latent_sensitivity": sensitivity,
        "wall_s": time.perf_counter() - t_start,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    return summary


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cuda:0")
    p.add_argument("--minutes", type=float, default=8.0, help="total wall-clock budget (both stages, evaluations)")
    p.add_argument("--out", default="runs/prior_curves")
    p.add_argument("--envs", type=int, default=4096)
    p.add_argument("--clips", type=int, default=400, help="clips of the procedural set")
    p.add_argument("--motion-seed", type=int, default=0)
    p.add_argument("--horizon", type=int, default=32)
    p.add_argument("--small", action="store_true", help="small networks (CPU checks) instead of the paper's")
    p.add_argument("--imitation-share", type=float, default=0.6, help="fraction of the budget for PHC-X (incl. setup)")
    p.add_argument("--bc-iterations", type=int, default=20, help="behaviour-cloning warm start of PHC-X (0: paper)")
    p.add_argument("--kl-anneal", type=int, default=100, help="iterations of the β warm-up")
    p.add_argument("--aggregate", type=int, default=4, help="DAgger memory: rollouts of the last N iterations")
    p.add_argument("--eval-clips", type=int, default=64, help="shortest clips of each evaluation")
    p.add_argument("--chunk", type=int, default=5, help="iterations between plot redraws")
    p.add_argument("--reserve-s", type=float, default=45.0, help="seconds kept for the PULSE-X evaluation and plots")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    wp.config.quiet = True
    run(args)


if __name__ == "__main__":
    main()
