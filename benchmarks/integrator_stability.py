"""Does an integrator setting survive random joint actions? Peak joint speed of GraspEnv worlds under noise.

Random joint actions (σ 0.36, the start of joint-space PPO) throw the humanoid into the air spinning; an
integrator that cannot take that step shows |q̇| of 10⁵ rad/s and more, and non-finite worlds are reset (the
scene logs each reset). Prints one line per run.

    python benchmarks/integrator_stability.py --integrator implicitfast --substeps 4 --seed 1
"""

from __future__ import annotations

import argparse
import time

import torch

from omnigrasp._warp import quiet_warp
from omnigrasp.rl.grasp_env import GraspEnv, GraspEnvCfg
from omnigrasp.sim import SceneCfg


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--integrator", default=SceneCfg.integrator, choices=("implicit", "implicitfast"))
    p.add_argument("--substeps", type=int, default=SceneCfg.substeps, help="integrator substeps per 1/60 s")
    p.add_argument("--cone", default=SceneCfg.cone, choices=("pyramidal", "elliptic"), help="friction cone")
    p.add_argument("--gather-factorisation", action="store_true", help="SceneCfg.gather_factorisation")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=300, help="policy steps")
    p.add_argument("--sigma", type=float, default=0.36, help="σ of the Gaussian joint actions")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--device", default="cpu")
    args = p.parse_args(argv)
    quiet_warp()
    scene = SceneCfg(
        on_overflow="warn", integrator=args.integrator, substeps=args.substeps, cone=args.cone,
        gather_factorisation=args.gather_factorisation,
    )
    env = GraspEnv(
        GraspEnvCfg(
            num_envs=args.envs, device=args.device, seed=args.seed, protocol="lift", max_objects=args.envs, scene=scene
        )
    )
    gen = torch.Generator(device=env.device).manual_seed(args.seed)
    peaks = []
    t0 = time.perf_counter()
    for _ in range(args.steps):
        env.step(torch.randn(args.envs, env.num_actions, generator=gen, device=env.device) * args.sigma)
        peaks.append(env.scene.joint_qd_all.abs().max().item())
    p99 = sorted(peaks)[int(0.99 * len(peaks))]
    print(
        f"{args.integrator} substeps={args.substeps} cone={args.cone} "
        f"{'gather LDL ' if args.gather_factorisation else ''}seed={args.seed}: peak |qd| {max(peaks):.1f} rad/s, "
        f"p99 {p99:.1f}, {time.perf_counter() - t0:.0f} s"
    )


if __name__ == "__main__":
    main()
