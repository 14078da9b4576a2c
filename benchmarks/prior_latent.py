"""How much does a PULSE-X prior's latent carry? Optionally distil a PHC-X teacher first, then probe the result.

Without a teacher it measures a prior file alone (default: the shipped ``assets/priors/pulsex_small.pt``) on
reference states of the procedural motion set, and reports the decoder's authority plainly: the PD-target change
[rad] per latent step of the grasp policy's σ 0.36 and the top singular value of ∂a/∂z
(:meth:`omnigrasp.motion_prior.LatentActionDecoder.latent_authority`)::

    python -m benchmarks.prior_latent                          # the shipped prior
    python -m benchmarks.prior_latent --prior checkpoints/prior_distill/prior.pt --out authority.json

With a teacher, the probe answers why a latent-action policy can or cannot steer the body through a prior:

- the encoder's shift from the prior (rms of μ_q − μ_p per dimension) and both σ's;
- the error against the teacher's own actions, along the teacher's rollouts, of the decoder fed the encoder's
  mean (z = μ_q) and fed the prior's mean alone (z = μ_p), normalised by the per-hinge action spread, next to
  the labels' variance: if both errors are equal, the goal adds nothing the prior cannot guess from
  proprioception, and the latent is collapsed;
- the mean |Δa| for random latent steps of a few sizes (0.36: the grasp policy's σ) and the singular values
  of the decoder's Jacobian in z at one state;
- how much the actions depend on the goal at all, for the teacher and for the student (encoder → decoder):
  the normalised mean square change of the action when each state's goal is swapped for another probe
  state's goal, proprioception kept. A teacher that ignores its goal cannot give the student a latent to
  learn; a student far below its teacher lost the goal in the distillation.

Usage::

    python -m benchmarks.prior_latent --teacher RUN/imitate/model_119.pt --kl-max 1e-3 --kl-min 1e-4 \\
        --minutes 10 --work /tmp/beta/b1e3 --out result.json
    python -m benchmarks.prior_latent --teacher ... --student RUN/distill/model_61.pt   # probe only
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import torch

from omnigrasp.motion_prior import ACTION_LOSSES


def _probe_states(env, teacher, rounds: int, steps: int):
    """Policy observations and teacher actions along teacher rollouts from ``rounds`` batches of clip starts."""
    obs, labels, tds = [], [], []
    for _ in range(rounds):
        env.start_clips(*env.sample_starts())
        for _ in range(steps):
            td = env.get_observations()
            with torch.no_grad():
                a = teacher(td)
            obs.append(td["policy"].clone())
            labels.append(a.clone())
            tds.append(td.clone())
            env.step(a)
    return torch.cat(obs), torch.cat(labels), torch.cat(tds)


def goal_dependence(act, obs: torch.Tensor, proprio_dim: int, scale: torch.Tensor, seed: int = 0) -> float:
    """Mean over states and hinges of ((act(s, g) − act(s, g'))/scale)², g' the goal of a random other state.

    ``act`` maps observations [B, proprio_dim + goal_dim] to actions; 0 means the goal is ignored.
    """
    gen = torch.Generator(device=obs.device).manual_seed(seed)
    perm = torch.randperm(obs.shape[0], generator=gen, device=obs.device)
    swapped = torch.cat([obs[:, :proprio_dim], obs[perm, proprio_dim:]], dim=-1)
    with torch.no_grad():
        return float(((act(obs) - act(swapped)) / scale).square().mean())


def probe(model, obs: torch.Tensor, labels: torch.Tensor, seed: int = 0, teacher_act=None) -> dict:
    """The latent figures of a PulseX ``model`` on policy observations ``obs`` with teacher actions ``labels``;
    with ``teacher_act`` (observations → the teacher's actions) also the teacher's goal dependence."""
    from omnigrasp.motion_prior import LatentActionDecoder

    model.eval()
    gen = torch.Generator(device=obs.device).manual_seed(seed)
    with torch.no_grad():
        s_n, mu_q, ls_q, mu_p, ls_p = model.distributions(obs)
        sd = model.action_norm.std + model.action_norm.eps
        a_p = model.decode(s_n, mu_p)
        out = {
            "states": int(obs.shape[0]),
            "encoder_shift_rms": float((mu_q - mu_p).square().mean().sqrt()),
            "sigma_q_mean": float(ls_q.exp().mean()),
            "sigma_p_mean": float(ls_p.exp().mean()),
            "label_var_normalised": float((((labels - labels.mean(0)) / sd) ** 2).mean()),
            "error_normalised_encoder": float(((model.decode(s_n, mu_q) - labels) / sd).square().mean()),
            "error_normalised_prior_only": float(((a_p - labels) / sd).square().mean()),
            "action_rms": float(a_p.square().mean().sqrt()),
            "goal_dependence_student": goal_dependence(model.act, obs, model.proprio_dim, sd, seed),
        }
        if teacher_act is not None:
            out["goal_dependence_teacher"] = goal_dependence(teacher_act, obs, model.proprio_dim, sd, seed)
        decoder = LatentActionDecoder(model.export(), device=obs.device)
        for scale in (0.36, 1.0, 3.0):
            out[f"mean_abs_da_step_{scale}"] = decoder.latent_sensitivity(obs[:, : decoder.proprio_dim], scale, gen)
    jac = torch.autograd.functional.jacobian(lambda z: model.decode(s_n[:1], z), mu_p[:1].detach())[0, :, 0, :]
    sv = torch.linalg.svdvals(jac)
    out["jacobian_singular_values_top5"] = [float(x) for x in sv[:5]]
    out["jacobian_singular_value_median"] = float(sv.median())
    return out


def reference_proprio(env, states: int):
    """Raw proprioception [states, 778] of reference states of ``env``'s clips (reference state initialisation puts
    the humanoid exactly into a random clip's pose at a random time)."""
    out = []
    while sum(len(x) for x in out) < states:
        env.start_clips(*env.sample_starts())
        out.append(env.get_observations()["policy"][:, : env.layout.proprio].clone())
    return torch.cat(out)[:states]


def authority(decoder, env, states: int = 64, seed: int = 0) -> dict:
    """:meth:`LatentActionDecoder.latent_authority` of ``decoder`` on ``states`` reference states of ``env``,
    checked before it is reported."""
    gen = torch.Generator(device=env.device).manual_seed(seed)
    out = decoder.latent_authority(reference_proprio(env, states), env.action_map, generator=gen)
    if not all(math.isfinite(v) for v in out.values()):
        raise SystemExit(f"non-finite latent authority {out}: the prior file or the probe states are broken")
    return out


def authority_lines(a: dict, name: str) -> str:
    """The two numbers that say whether the latent steers, in words."""
    return (f"{name}: a latent step of σ {a['sigma']} moves the PD targets by {a['pd_step_rad']:.4f} rad on average "
            f"(rms {a['pd_step_rms_rad']:.4f}); top singular value of ∂a/∂z {a['jacobian_top_sv']:.3f} per unit z "
            f"(PD targets: {a['jacobian_top_sv_rad']:.3f} rad per unit z, largest {a['jacobian_top_sv_rad_max']:.3f}), "
            f"median over {min(a['states'], 32)} of {a['states']} reference states")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--teacher", default=None,
                    help="PHC-X checkpoint (labels the probe states; distillation teacher); without it only the "
                         "decoder authority of --prior is measured")
    ap.add_argument("--prior", default=None, help="prior file whose decoder authority to measure (default: the shipped one)")
    ap.add_argument("--states", type=int, default=64, help="reference states of the authority measure")
    ap.add_argument("--student", default=None, help="a PULSE-X checkpoint to probe; without it one is distilled first")
    ap.add_argument("--kl-max", type=float, default=1.0e-2)
    ap.add_argument("--kl-min", type=float, default=1.0e-3)
    ap.add_argument("--kl-anneal", type=int, default=20)
    ap.add_argument("--minutes", type=float, default=10.0, help="distillation wall-clock budget")
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--clips", type=int, default=32)
    ap.add_argument("--hidden", default="512,512")
    ap.add_argument("--aggregate", type=int, default=1000)
    ap.add_argument("--action-loss", default="norm", choices=ACTION_LOSSES, help="DistillCfg.action_loss")
    ap.add_argument("--max-grad-norm", type=float, default=5.0, help="gradient norm clip of the distillation")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--work", default="runs/prior_latent")
    ap.add_argument("--out", default=None, help="write the figures here as JSON")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.device == "cpu":
        torch.set_num_threads(1)

    from omnigrasp.motion_prior import LatentActionDecoder, PulseXCfg, default_prior_path, latent_action_decoder
    from omnigrasp.motion_prior.training import DistillCfg, load_imitation_policy, load_pulsex, train_distillation
    from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg

    env_cfg = ImitationEnvCfg(
        num_envs=args.envs, device=args.device, seed=args.seed, motions="procedural", procedural_clips=args.clips
    )
    env = ImitationEnv(env_cfg)
    result: dict = {"teacher": args.teacher, "device": args.device, "created": time.strftime("%Y-%m-%d %H:%M:%S")}
    if args.teacher is None:
        prior = Path(args.prior) if args.prior else default_prior_path()
        result.update(prior=str(prior), authority=authority(latent_action_decoder(prior, env.device), env, args.states,
                                                            args.seed))
        print(json.dumps(result, indent=1))
        print(authority_lines(result["authority"], prior.name))
        _write(result, args.out)
        return result
    student = args.student
    if student is None:
        hidden = tuple(int(x) for x in args.hidden.split(","))
        pulse = PulseXCfg(
            latent_dim=48, encoder_hidden_dims=hidden, prior_hidden_dims=hidden, decoder_hidden_dims=hidden
        )
        dcfg = DistillCfg(
            teacher=args.teacher, env=env_cfg, pulse=pulse, kl_coef_min=args.kl_min, kl_coef_max=args.kl_max,
            kl_anneal_iterations=args.kl_anneal, aggregate_iterations=args.aggregate, max_iterations=10**9,
            max_wall_s=60.0 * args.minutes, save_interval=10**9, run_dir=args.work, seed=args.seed,
            max_grad_norm=args.max_grad_norm, action_loss=args.action_loss,
        )
        run = train_distillation(dcfg, env=env)
        last = run.records[-1]
        student = str(Path(args.work) / f"model_{last['iteration']}.pt")
        result["distillation"] = {
            "kl_min": args.kl_min, "kl_max": args.kl_max, "max_grad_norm": args.max_grad_norm,
            "action_loss": args.action_loss,
            "iterations": len(run.records), "wall_s": last["wall_s"],
            "final": {k: last[k] for k in ("loss", "action_mse", "kl", "grad_norm", "grad_norm_max")},
        }
    result["student"] = student
    teacher = load_imitation_policy(args.teacher, env)
    obs, labels, tds = _probe_states(env, teacher, rounds=4, steps=30)

    def teacher_act(policy_obs: torch.Tensor) -> torch.Tensor:
        td = tds.clone()
        td["policy"] = policy_obs
        return teacher(td)

    model = load_pulsex(student)
    result["probe"] = probe(model, obs, labels, seed=args.seed, teacher_act=teacher_act)
    decoder = LatentActionDecoder(model.export(), device=env.device)
    result["authority"] = authority(decoder, env, args.states, args.seed)
    print(json.dumps(result, indent=1))
    print(authority_lines(result["authority"], Path(student).name))
    _write(result, args.out)
    return result


def _write(result: dict, out: str | None) -> None:
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
