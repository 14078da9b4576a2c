"""Do the objects of a set rest stably on the table? One world per object, all in one batch.

Every object starts a little above its resting height on the table (x 0.4 m, in front of the standing
humanoid, which holds its rest pose), the scene steps ``--duration`` seconds, and an object counts as
stable when it stays finite and, after ``--settle`` seconds, drifts no more than ``--drift`` from where
it settled. Prints a text summary and writes JSON (``--json``).

    python benchmarks/objects_rest.py --device cuda:0                 # the whole procedural set
    python benchmarks/objects_rest.py --device cpu --limit 6          # a quick check
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import defaultdict

import torch
import warp as wp

from omnigrasp.objects import load_objects
from omnigrasp.sim import Scene, SceneCfg


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--device", default="cpu", help="cpu or cuda:0")
    p.add_argument("--set", default="procedural", help="object set (default procedural)")
    p.add_argument("--split", default="all", choices=("train", "val", "test", "all"))
    p.add_argument("--limit", type=int, default=0, help="at most this many objects, round-robin over families (0: all)")
    p.add_argument("--family", action="append", help="only this family (repeatable)")
    p.add_argument("--duration", type=float, default=1.0, help="simulated time [s]")
    p.add_argument("--settle", type=float, default=0.3, help="time allowed to settle before drift is measured [s]")
    p.add_argument("--drop", type=float, default=0.002, help="start height above the resting height [m]")
    p.add_argument("--drift", type=float, default=0.005, help="largest drift after settling that counts as stable [m]")
    p.add_argument("--self-collision", action=argparse.BooleanOptionalAction, default=True,
                   help="humanoid self-collision (default on)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON")
    return p.parse_args(argv)


def _tilt_deg(q0: torch.Tensor, q1: torch.Tensor) -> torch.Tensor:
    """Rotation angle between two batches of unit quaternions (xyzw) [deg]."""
    dot = (q0 * q1).sum(dim=-1).abs().clamp(max=1.0)
    return torch.rad2deg(2.0 * torch.acos(dot))


def run(args: argparse.Namespace) -> dict:
    t0 = time.perf_counter()
    objects = load_objects(args.set, args.split, families=args.family, limit=args.limit or None, device=args.device)
    t_objects = time.perf_counter() - t0
    n = len(objects)
    cfg = SceneCfg(num_worlds=n, device=args.device, self_collision=args.self_collision, on_overflow="warn",
                   health_check_interval=0)
    t0 = time.perf_counter()
    scene = Scene(cfg, objects=objects, object_ids=list(range(n)))
    t_scene = time.perf_counter() - t0
    dev = scene.torch_device
    rest = torch.tensor([o.rest_height for o in objects], dtype=torch.float32, device=dev)
    q = scene.default_joint_q.clone()
    q[:, scene.object_q_slice.start + 2] += args.drop
    scene.reset_worlds(torch.ones(n, dtype=torch.bool, device=dev), joint_q=q)
    hinge0 = scene.joint_q.clone()
    root0 = scene.body_pos[:, 0].clone()
    steps = round(args.duration / cfg.policy_dt)
    settle = round(args.settle / cfg.policy_dt)
    if not 0 < settle < steps:
        raise SystemExit(f"--settle {args.settle} s must be shorter than --duration {args.duration} s")
    targets = torch.zeros(n, scene.spec.dof_count, device=dev)
    # Scene reports only a count of non-finite resets; its per-step mask tells which worlds (read-only use)
    nonfinite_mask = wp.to_torch(scene._nonfinite_mask)[:n]
    nonfinite = torch.zeros(n, dtype=torch.bool, device=dev)
    settled = None
    drift = torch.zeros(n, device=dev)
    min_body_dist = torch.full((n,), math.inf, device=dev)
    wp.synchronize_device(scene.device)
    t0 = time.perf_counter()
    for k in range(steps):
        scene.step(targets)
        nonfinite |= nonfinite_mask
        pos = scene.object_pose[:, :3]
        min_body_dist = torch.minimum(min_body_dist, (scene.body_pos - pos[:, None]).norm(dim=-1).min(dim=1).values)
        if k + 1 == settle:
            settled = scene.object_pose.clone()
        elif settled is not None:
            drift = torch.maximum(drift, torch.nan_to_num((pos - settled[:, :3]).norm(dim=-1), nan=math.inf))
    wp.synchronize_device(scene.device)
    t_steps = time.perf_counter() - t0
    health = scene.check_health()
    # the workload must have run: time advanced and the PD-held humanoid sagged under gravity
    moved = float((scene.joint_q - hinge0).abs().max())
    if not moved > 0.0:
        raise RuntimeError("the humanoid's joints did not move at all: the scene did not step")
    final = scene.object_pose.clone()
    finite = torch.isfinite(final).all(dim=1) & ~nonfinite
    height_err = final[:, 2] - (cfg.table_top + rest)
    tilt = _tilt_deg(settled[:, 3:7], final[:, 3:7])
    root_drop = root0[:, 2] - scene.body_pos[:, 0, 2]
    stable = finite & (drift <= args.drift)
    rows = []
    per_family: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for i, o in enumerate(objects):
        per_family[o.family][1] += 1
        per_family[o.family][0] += int(stable[i])
        rows.append({
            "name": o.name, "family": o.family, "hulls": o.hull_count, "stable": bool(stable[i]),
            "finite": bool(finite[i]), "drift_mm": round(1e3 * float(drift[i]), 3),
            "height_error_mm": round(1e3 * float(height_err[i]), 3), "tilt_deg": round(float(tilt[i]), 3),
            "humanoid_min_distance_m": round(float(min_body_dist[i]), 3), "humanoid_root_drop_m": round(float(root_drop[i]), 3),
        })
    result = {
        "device": str(scene.device), "set": args.set, "split": args.split, "objects": n, "stable": int(stable.sum()),
        "unstable": [r for r in rows if not r["stable"]],
        "per_family": {k: {"stable": v[0], "total": v[1]} for k, v in per_family.items()},
        "criteria": {"duration_s": args.duration, "settle_s": args.settle, "drop_m": args.drop, "drift_m": args.drift},
        "worst": {"drift_mm": max(r["drift_mm"] for r in rows), "abs_height_error_mm": max(abs(r["height_error_mm"]) for r in rows),
                  "tilt_deg": max(r["tilt_deg"] for r in rows)},
        "humanoid": {"max_root_drop_m": round(float(root_drop.max()), 3), "min_body_to_object_m": round(float(min_body_dist.min()), 3)},
        "health": health,
        "timing": {"load_objects_s": round(t_objects, 2), "scene_build_s": round(t_scene, 2), "steps": steps,
                   "step_s": round(t_steps, 3), "world_steps_per_s": round(n * steps / t_steps, 1)},
        "scene": scene.summary(),
        "objects_detail": rows,
    }
    return result


def report(result: dict) -> str:
    lines = [
        f"objects_rest: {result['stable']}/{result['objects']} objects of {result['set']}/{result['split']} rest stably "
        f"on {result['device']} (drift <= {1e3 * result['criteria']['drift_m']:g} mm after {result['criteria']['settle_s']:g} s, "
        f"{result['criteria']['duration_s']:g} s simulated)",
        f"worst drift {result['worst']['drift_mm']:.2f} mm, worst height error {result['worst']['abs_height_error_mm']:.2f} mm, "
        f"worst tilt {result['worst']['tilt_deg']:.2f} deg; humanoid root dropped at most {result['humanoid']['max_root_drop_m']:.3f} m, "
        f"came no closer than {result['humanoid']['min_body_to_object_m']:.3f} m to an object",
        f"timing: objects {result['timing']['load_objects_s']} s, scene {result['timing']['scene_build_s']} s, "
        f"{result['timing']['steps']} steps in {result['timing']['step_s']} s ({result['timing']['world_steps_per_s']} world-steps/s)",
        "per family: " + ", ".join(f"{k} {v['stable']}/{v['total']}" for k, v in result["per_family"].items()),
    ]
    for r in result["unstable"]:
        lines.append(f"  UNSTABLE {r['name']} ({r['family']}, {r['hulls']} parts): drift {r['drift_mm']} mm, "
                     f"height error {r['height_error_mm']} mm, tilt {r['tilt_deg']} deg, finite {r['finite']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    args = parse_args(argv)
    result = run(args)
    print(report(result))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
        print(f"wrote {args.json}")
    return 0 if result["stable"] == result["objects"] else 1


if __name__ == "__main__":
    sys.exit(main())
