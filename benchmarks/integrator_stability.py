"""Does an integrator setting survive random joint actions? Peak joint speed of GraspEnv worlds under noise.

Random joint actions (σ 0.36, the start of joint-space PPO) throw the humanoid into the air spinning; an
integrator that cannot take that step shows |q̇| of 10⁵ rad/s and more, and non-finite worlds are reset (the
scene logs each reset). Prints one line per run. ``--latent`` acts through the shipped motion prior instead (how
its motions fare under a physics setting).

    python benchmarks/integrator_stability.py --seed 1                      # the default: 120 Hz, 500 N·m limit
    python benchmarks/integrator_stability.py --substeps 4 --humanoid unlimited.yaml --seed 1
    python benchmarks/integrator_stability.py --latent --steps 120 --seed 1
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import torch

from omnigrasp.motion_prior import action_decoder_for
from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg
from omnigrasp.sim import SceneCfg
from omnigrasp.warp_setup import quiet_warp


def add_random_action_arguments(p: argparse.ArgumentParser, steps: int) -> None:
    """The options of a GraspEnv driven by random actions (:func:`random_action_env`): worlds, policy steps, σ,
    latent or joint actions, seed and device."""
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--steps", type=int, default=steps, help="policy steps")
    p.add_argument("--sigma", type=float, default=0.36, help="σ of the Gaussian actions")
    p.add_argument("--latent", action="store_true",
                   help="act through the shipped motion prior's decoder (Gaussian 48-d latents) instead of joint targets")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--device", default="cpu")


def random_action_env(args: argparse.Namespace, scene: SceneCfg) -> tuple[GraspEnv, Callable[[], torch.Tensor]]:
    """A lift-protocol GraspEnv of ``args.envs`` worlds on ``scene`` (one object each) and a function drawing its
    next random action: Gaussian, σ ``args.sigma``, seeded, latent through the shipped prior with ``args.latent``."""
    env = GraspEnv(
        GraspEnvCfg(
            num_envs=args.envs, device=args.device, seed=args.seed, protocol="lift", max_objects=args.envs, scene=scene
        ),
        action_decoder=action_decoder_for("latent" if args.latent else "joint", None, args.device),
    )
    gen = torch.Generator(device=env.device).manual_seed(args.seed)
    return env, lambda: torch.randn(args.envs, env.num_actions, generator=gen, device=env.device) * args.sigma


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--integrator", default=SceneCfg.integrator, choices=("implicit", "implicitfast"))
    p.add_argument("--substeps", type=int, default=SceneCfg.substeps, help="integrator substeps per 1/60 s")
    p.add_argument("--cone", default=SceneCfg.cone, choices=("pyramidal", "elliptic"), help="friction cone")
    p.add_argument("--gather-factorisation", action=argparse.BooleanOptionalAction,
                   default=SceneCfg.gather_factorisation, help="SceneCfg.gather_factorisation")
    p.add_argument("--humanoid", default=None, metavar="YAML", help="humanoid table (default: the shipped one)")
    add_random_action_arguments(p, steps=300)
    args = p.parse_args(argv)
    quiet_warp()
    scene = SceneCfg(
        on_overflow="warn", integrator=args.integrator, substeps=args.substeps, cone=args.cone,
        gather_factorisation=args.gather_factorisation, humanoid_path=args.humanoid,
    )
    env, random_action = random_action_env(args, scene)
    peaks = []  # per step: (|q̇| of the humanoid's fastest DoF, that DoF, the step)
    object_peak = 0.0  # the object's fastest velocity component (knocked objects spin: a light one fast)
    humanoid = slice(0, env.scene.dof_qd_slice.stop)
    root_top = 0.0  # the highest the pelvis got [m] (0.95 standing; random joint torques can throw it up)
    down = 0  # world-steps with the pelvis below 0.6 m (fallen)
    t0 = time.perf_counter()
    for step in range(args.steps):
        env.step(random_action())
        speed = env.scene.joint_qd_all.abs().amax(dim=0)
        peaks.append((speed[humanoid].max().item(), int(speed[humanoid].argmax()), step))
        object_peak = max(object_peak, speed[humanoid.stop :].max().item())
        root_top = max(root_top, env.scene.body_pos[:, 0, 2].max().item())
        down += int((env.scene.body_pos[:, 0, 2] < 0.6).sum())
    p99 = sorted(v for v, _, _ in peaks)[int(0.99 * len(peaks))]
    top, dof, at = max(peaks)
    print(
        f"{args.integrator} substeps={args.substeps} cone={args.cone} {'latent ' if args.latent else ''}"
        f"{'gather LDL ' if args.gather_factorisation else ''}seed={args.seed}: humanoid peak |qd| {top:.1f} rad/s "
        f"({dof_name(env.scene, dof)}, step {at}), p99 {p99:.1f}; object peak {object_peak:.1f}; "
        f"pelvis up to {root_top:.2f} m, below 0.6 m in {100 * down / (args.envs * args.steps):.1f} % of world-steps; "
        f"{time.perf_counter() - t0:.0f} s"
    )


def dof_name(scene, dof: int) -> str:
    """What humanoid DoF ``dof`` of a world's velocity vector is: the root's linear or angular part, or a hinge."""
    hinges = scene.dof_qd_slice
    if dof < hinges.start:
        return "root linear" if dof < 3 else "root angular"
    body = scene.spec.bodies[1 + (dof - hinges.start) // 3]
    return f"{body.name}_{'xyz'[(dof - hinges.start) % 3]}"


if __name__ == "__main__":
    main()
