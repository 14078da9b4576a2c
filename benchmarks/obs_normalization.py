"""How large do normalised observations get? rsl-rl's running normaliser fed a GraspEnv rollout, per block.

GraspEnv worlds act at random (``--latent``: through the shipped motion prior's decoder; otherwise Gaussian joint
targets σ 0.36). The policy observations of every step update rsl-rl's ``EmpiricalNormalization`` and are then
normalised by it, as in rsl-rl's rollout. Prints one JSON line: per observation block (``ObsLayout.describe``) the
largest |normalised| and |raw| value, and how often a normalised value exceeded ``--clip`` (PPOCfg.obs_clip).

    python benchmarks/obs_normalization.py --latent            # 8 worlds, 240 policy steps on CPU (~75 s)
"""

from __future__ import annotations

import argparse
import json

import torch
from rsl_rl.modules import EmpiricalNormalization

from benchmarks.integrator_stability import add_random_action_arguments, random_action_env
from omnigrasp.rl import ObsLayout
from omnigrasp.rl.ppo import PPOCfg
from omnigrasp.sim import SceneCfg
from omnigrasp.warp_setup import quiet_warp


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_random_action_arguments(p, steps=240)
    p.add_argument("--clip", type=float, default=PPOCfg.obs_clip, help="clip to count exceedances of")
    args = p.parse_args(argv)
    quiet_warp()
    env, random_action = random_action_env(args, SceneCfg(on_overflow="warn", health_check_interval=0))
    blocks = {k: v for k, v in ObsLayout().describe().items() if k != "policy_total"}
    obs = env.get_observations()["policy"]
    if obs.shape[-1] != sum(blocks.values()):
        raise RuntimeError(f"policy observations have {obs.shape[-1]} values, ObsLayout {sum(blocks.values())}")
    norm = EmpiricalNormalization(obs.shape[-1]).to(env.device).train()
    peak = torch.zeros(obs.shape[-1], device=env.device)
    raw_peak = torch.zeros_like(peak)
    over = torch.zeros_like(peak)
    for _ in range(args.steps):
        norm.update(obs)
        z = norm(obs).abs()
        peak = torch.maximum(peak, z.amax(dim=0))
        raw_peak = torch.maximum(raw_peak, obs.abs().amax(dim=0))
        over += (z > args.clip).sum(dim=0)
        obs = env.step(random_action())[0]["policy"]
    report, start = {}, 0
    for name, size in blocks.items():
        part = slice(start, start + size)
        report[name] = {"normalised_max": round(peak[part].max().item(), 2), "raw_max": round(raw_peak[part].max().item(), 2),
                        "values_over_clip": int(over[part].sum().item())}
        start += size
    print(json.dumps({"actions": "latent" if args.latent else "joint", "worlds": args.envs, "policy_steps": args.steps, "clip": args.clip,
                      "values": args.envs * args.steps * obs.shape[-1], "blocks": report}))


if __name__ == "__main__":
    main()
