"""Physics-only throughput: N humanoids standing on the ground under PD control (contacts active).

    python -m benchmarks.physics --envs 4096 --steps 300 --device cuda:0 [--json]

The result is checked before it is reported: every world must still be finite and the run must have
moved the humanoids (a workload that silently did nothing is not fast).
"""

from __future__ import annotations

import argparse
import json
import time

import torch
import warp as wp


def solver_load(scene) -> dict:
    """What the constraint solver faced in the last integrator step: its iterations, mean and max over the worlds
    (the CUDA graph's solver loop runs until the slowest world converges or the limit is reached), and the
    contacts and constraint rows per world (a standing humanoid has 19 and 76)."""
    d = scene.solver.mjw_data
    niter, nefc = d.solver_niter.numpy(), d.nefc.numpy()
    return {"solver_iterations_mean": float(niter.mean()), "solver_iterations_max": int(niter.max()),
            "solver_iteration_limit": scene.cfg.iterations,
            "contacts_per_world": int(d.nacon.numpy()[0]) / scene.cfg.num_worlds,
            "constraint_rows_mean": float(nefc.mean()), "constraint_rows_max": int(nefc.max())}


def run_physics_bench(
    num_worlds: int,
    steps: int,
    device: str = "cpu",
    *,
    warmup: int = 5,
    **scene_overrides,
) -> dict:
    """Build the scene, step it ``steps`` policy steps with PD targets at the rest pose, and time it."""
    from omnigrasp.sim import Scene, SceneCfg, mjwarp_patch
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    t0 = time.perf_counter()
    cfg = SceneCfg(num_worlds=num_worlds, device=device, health_check_interval=0, **scene_overrides)
    scene = Scene(cfg)
    build_s = time.perf_counter() - t0
    targets = torch.zeros(num_worlds, 153, device=scene.torch_device)
    start_pelvis = scene.body_pos[:, 0].clone()
    for _ in range(warmup):
        scene.step(targets)
    wp.synchronize_device(scene.device)
    t1 = time.perf_counter()
    for _ in range(steps):
        scene.step(targets)
    wp.synchronize_device(scene.device)
    elapsed = time.perf_counter() - t1
    health = scene.check_health()
    finite = bool(torch.isfinite(scene.joint_q_all).all().item())
    moved = float((scene.body_pos[:, 0] - start_pelvis).norm(dim=-1).mean().item())
    pelvis_z = scene.body_pos[:, 0, 2]
    if not finite or moved == 0.0:
        raise RuntimeError(f"benchmark workload invalid: finite={finite}, mean pelvis motion {moved} m")
    d = scene.solver.mjw_data
    # the gather kernels against MuJoCo-Warp's on this device and these states (a wrong factor is not fast)
    discrepancy = mjwarp_patch.factor_discrepancy(scene.solver.mjw_model, d) if scene.gather_factorisation else None
    load = solver_load(scene)
    policy_sps = num_worlds * steps / elapsed
    return {
        "device": str(scene.device) + (f" ({torch.cuda.get_device_name()})" if scene.device.is_cuda else ""),
        "num_worlds": num_worlds,
        "steps": steps,
        "elapsed_s": elapsed,
        "build_s": build_s,
        "policy_steps_per_s": policy_sps,
        "integrator_steps_per_s": policy_sps * cfg.steps_per_policy_step,
        "integrator_steps_per_policy_step": cfg.steps_per_policy_step,
        "integrator_dt": cfg.integrator_dt,
        "integrator": cfg.integrator,
        "iterations": cfg.iterations,
        "ls_iterations": cfg.ls_iterations,
        "self_collision": cfg.self_collision,
        "gather_factorisation": scene.gather_factorisation and mjwarp_patch.LAUNCH,
        "gather_factor_discrepancy": discrepancy,
        "cuda_graph": scene.summary()["cuda_graph"],
        "nconmax_per_world": scene.nconmax,
        "njmax_per_world": scene.njmax,
        "contacts_per_world_at_end": load["contacts_per_world"],
        "constraint_rows_per_world_at_end": load["constraint_rows_mean"],
        "max_constraint_rows_at_end": load["constraint_rows_max"],
        "upright_fraction": float((pelvis_z > 0.7).float().mean().item()),
        "overflow_worlds": health["overflow_worlds"],
        "nonfinite_resets": health["nonfinite_resets"],
    }


def kernel_profile(step, steps: int, top: int = 15) -> dict:
    """Per-kernel GPU time of ``steps`` calls of ``step`` (which must launch its kernels one by one, not as a
    CUDA graph), summed per kernel name: the ``top`` kernels with their share, ms and launches per call."""
    wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
    for _ in range(steps):
        step()
    results = wp.timing_end()
    totals: dict[str, list[float]] = {}
    for r in results:
        name = r.name.split("<")[0].split("(")[0]
        entry = totals.setdefault(name, [0.0, 0])
        entry[0] += r.elapsed
        entry[1] += 1
    total = sum(v[0] for v in totals.values())
    rows = sorted(totals.items(), key=lambda kv: -kv[1][0])[:top]
    return {
        "steps": steps,
        "kernel_ms_per_policy_step": total / steps,
        "top_kernels": [
            {"kernel": k, "ms_per_policy_step": v[0] / steps, "launches_per_step": v[1] / steps, "share": v[0] / total}
            for k, v in rows
        ],
    }


def profile_physics(num_worlds: int, steps: int, device: str, top: int = 15, **scene_overrides) -> dict:
    """Per-kernel GPU time of the physics step (run without the CUDA graph, so kernels are timed one by one)."""
    from omnigrasp.sim import Scene, SceneCfg
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    scene = Scene(SceneCfg(num_worlds=num_worlds, device=device, cuda_graph=False, health_check_interval=0, **scene_overrides))
    targets = torch.zeros(num_worlds, 153, device=scene.torch_device)
    for _ in range(3):
        scene.step(targets)
    return {"num_worlds": num_worlds, **kernel_profile(lambda: scene.step(targets), steps, top)}


def format_result(r: dict) -> str:
    return (
        f"{r['num_worlds']:>6} worlds on {r['device']}: {r['policy_steps_per_s']:>12,.0f} policy-steps/s, "
        f"{r['integrator_steps_per_s']:>12,.0f} integrator steps/s ({r['integrator_steps_per_policy_step']} of "
        f"{r['integrator_dt'] * 1000:.2f} ms per 1/30 s policy step, {r['iterations']} solver iterations); "
        f"{r['contacts_per_world_at_end']:.1f} contacts and {r['constraint_rows_per_world_at_end']:.0f} constraint rows "
        f"per world at the end; {100 * r['upright_fraction']:.0f}% upright; build {r['build_s']:.1f} s"
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's options, except ``--device`` (its caller adds that: ``main`` here, or ``omnigrasp bench``)."""
    from omnigrasp.cli import positive_int

    p.add_argument("--envs", type=positive_int, nargs="+", default=[4], help="number of worlds (several: one run each)")
    p.add_argument("--steps", type=positive_int, default=20, help="policy steps (1/30 s each) to time")
    p.add_argument("--substeps", type=positive_int, default=None,
                   help="integrator substeps per 1/60 s sim step (default: SceneCfg's 2, i.e. 1/120 s each)")
    p.add_argument("--integrator", default=None, choices=("implicit", "implicitfast"),
                   help="MuJoCo integrator (default: SceneCfg's implicitfast)")
    p.add_argument("--iterations", type=positive_int, default=None,
                   help="most constraint-solver iterations per integrator step (default: SceneCfg's 5)")
    p.add_argument("--ls-iterations", type=positive_int, default=None,
                   help="most line-search iterations per solver iteration (default: SceneCfg's 5)")
    p.add_argument("--no-self-collision", action="store_true", help="disable humanoid self-collision")
    p.add_argument("--nconmax", type=positive_int, default=None, help="contacts per world (default: derived from the model)")
    # default None: SceneCfg's (the gather), without importing the simulator to build the CLI
    p.add_argument("--gather-factorisation", action=argparse.BooleanOptionalAction, default=None,
                   help="factorise the mass matrix with omnigrasp's gather-form LDL kernels (SceneCfg.gather_factorisation,"
                        " the default); --no-gather-factorisation: MuJoCo-Warp's")
    p.add_argument("--njmax", type=positive_int, default=None, help="constraint rows per world (default: derived from the model)")
    p.add_argument("--json", action="store_true", help="print JSON lines instead of text")
    p.add_argument("--profile", action="store_true", help="also time every kernel (CUDA only, first --envs size)")


def run_from_args(args) -> list[dict]:
    overrides = {}
    if args.substeps is not None:
        overrides["substeps"] = args.substeps
    if args.integrator is not None:
        overrides["integrator"] = args.integrator
    if args.iterations is not None:
        overrides["iterations"] = args.iterations
    if args.ls_iterations is not None:
        overrides["ls_iterations"] = args.ls_iterations
    if args.no_self_collision:
        overrides["self_collision"] = False
    if args.nconmax is not None:
        overrides["nconmax"] = args.nconmax
    if args.njmax is not None:
        overrides["njmax"] = args.njmax
    if args.gather_factorisation is not None:
        overrides["gather_factorisation"] = args.gather_factorisation
    results = []
    for n in args.envs:
        r = run_physics_bench(n, args.steps, args.device, **overrides)
        results.append(r)
        print(json.dumps(r) if args.json else format_result(r), flush=True)
    if args.profile:
        prof = profile_physics(args.envs[0], min(args.steps, 10), args.device, **overrides)
        results.append(prof)
        if args.json:
            print(json.dumps(prof), flush=True)
        else:
            print(f"profile at {prof['num_worlds']} worlds: {prof['kernel_ms_per_policy_step']:.2f} ms of kernels per policy step")
            for row in prof["top_kernels"]:
                print(f"  {100 * row['share']:5.1f}%  {row['ms_per_policy_step']:7.3f} ms  x{row['launches_per_step']:5.1f}  {row['kernel']}")
    return results


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    p.add_argument("--device", default="cpu", help='"cpu" or "cuda:0"')
    run_from_args(p.parse_args())


if __name__ == "__main__":
    main()
