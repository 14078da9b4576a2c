"""Do synthesised pre-grasps hold? Every object of a set, its top-k grasps, one batched floating-hand lift test.

For each object: synthesise pre-grasps (fresh, the pre-grasp cache is not read), then close floating hands
on the best ``--top-k`` of every object at once (one world per pair) and lift 20 cm. Reports the share of
objects with at least one grasp that holds (goal: at least 90%), per family, and the synthesis time per
object; the JSON (``--out``) is rewritten after each stage, so a cut-off run leaves what it had.

    python benchmarks/pregrasp_holds.py --device cuda:0 --out pregrasp_holds.json      # the procedural set
    python benchmarks/pregrasp_holds.py --device cpu --limit 5                           # a quick check
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from multiprocessing import get_context
from pathlib import Path

from omnigrasp.grasps import LiftTestCfg, PreGraspSynthesisCfg, PreGraspSynthesizer, cpu_only_children, lift_test
from omnigrasp.objects import load_objects
from omnigrasp.sim import load_humanoid_spec


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--device", default="cpu", help="device of the lift test: cpu or cuda:0")
    p.add_argument("--set", default="procedural", help="object set (default procedural)")
    p.add_argument("--split", default="all", choices=("train", "val", "test", "all"))
    p.add_argument("--limit", type=int, default=0, help="at most this many objects, round-robin over families (0: all)")
    p.add_argument("--family", action="append", help="only this family (repeatable)")
    p.add_argument("--names", help="only these objects, comma-separated (e.g. box_000,tool_003)")
    p.add_argument("--synth", action="append", default=[], metavar="KEY=VALUE",
                   help="override a PreGraspSynthesisCfg field (repeatable; tuples as 0.0,35.0)")
    p.add_argument("--lift", action="append", default=[], metavar="KEY=VALUE",
                   help="override a LiftTestCfg field (repeatable; --cone and --impratio set those two)")
    p.add_argument("--top-k", type=int, default=None, help="grasps per object in the lift test (default: all that synthesis keeps)")
    p.add_argument("--workers", type=int, default=None,
                   help="synthesis processes on CPU (default: one per core, at most 16; 1: in this process on --synth-device)")
    p.add_argument("--synth-device", default="cpu", help="torch device of synthesis with --workers 1 (default cpu)")
    p.add_argument("--cone", default="elliptic", choices=("elliptic", "pyramidal"), help="friction cone of the lift test")
    p.add_argument("--impratio", type=float, default=10.0, help="friction impedance ratio of the lift test")
    p.add_argument("--seed", type=int, default=0, help="synthesis seed")
    p.add_argument("--lift-after", metavar="FILE",
                   help="start the lift test only once FILE exists (another job is timing the GPU until then)")
    p.add_argument("--lift-wait-max", type=float, default=900.0, metavar="S",
                   help="with --lift-after: start the lift test anyway after S seconds of waiting")
    p.add_argument("--out", metavar="FILE.json", help="write results as JSON (rewritten after each stage)")
    return p.parse_args(argv)


def cfg_overrides(cls, items: list[str], flag: str) -> dict:
    """``KEY=VALUE`` strings → keyword arguments of the dataclass ``cls``, typed by the field's default."""
    defaults = cls()
    out: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not hasattr(defaults, key):
            raise SystemExit(f"{flag} {item!r}: expected KEY=VALUE with KEY a {cls.__name__} field")
        d = getattr(defaults, key)
        if isinstance(d, tuple):
            kind = type(d[0]) if d else float
            out[key] = tuple(kind(v) for v in value.split(",") if v)
        elif isinstance(d, bool):
            out[key] = value.lower() in ("1", "true", "yes")
        else:
            out[key] = type(d)(value)
    return out


_SYN: dict = {}


def _init(cfg: dict) -> None:
    import torch

    torch.set_num_threads(1)
    _SYN["s"] = PreGraspSynthesizer(load_humanoid_spec(), PreGraspSynthesisCfg(**cfg))


def _synth(asset):
    t0 = time.perf_counter()
    grasps = _SYN["s"].synthesize(asset)
    return grasps, time.perf_counter() - t0


def _write(path: str | None, result: dict) -> None:
    if path:
        tmp = Path(path).with_suffix(".tmp")
        tmp.write_text(json.dumps(result, indent=1))
        os.replace(tmp, path)


def run(args: argparse.Namespace) -> dict:
    result: dict = {"args": vars(args), "stage": "objects"}
    t0 = time.perf_counter()
    objects = load_objects(args.set, args.split, families=args.family, limit=args.limit or None, device=args.device)
    if args.names:
        wanted = args.names.split(",")
        missing = sorted(set(wanted) - {o.name for o in objects})
        if missing:
            raise SystemExit(f"--names: no object {missing} in {args.set}/{args.split}")
        objects = [o for o in objects if o.name in wanted]
    result["objects"] = len(objects)
    result["load_seconds"] = round(time.perf_counter() - t0, 2)
    _write(args.out, result)

    cfg = PreGraspSynthesisCfg(seed=args.seed, **cfg_overrides(PreGraspSynthesisCfg, args.synth, "--synth"))
    workers = args.workers if args.workers is not None else min(16, os.cpu_count() or 1)
    workers = max(1, min(workers, len(objects)))
    t0 = time.perf_counter()
    outs: list = []

    def progress(item) -> None:
        outs.append(item)
        print(f"\rsynthesis {len(outs)}/{len(objects)}", end="", file=sys.stderr, flush=True)
        if len(outs) % 20 == 0:  # partial results while synthesis runs
            result["synthesised_so_far"] = {o.name: len(g) for o, (g, _) in zip(objects, outs)}
            _write(args.out, result)

    if workers == 1:
        syn = PreGraspSynthesizer(load_humanoid_spec(), cfg, args.synth_device)
        for o in objects:
            t1 = time.perf_counter()
            progress((syn.synthesize(o), time.perf_counter() - t1))
    else:
        with cpu_only_children(), ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init,
                                                      initargs=(asdict(cfg),)) as pool:
            for item in pool.map(_synth, objects, chunksize=1):
                progress(item)
    print(file=sys.stderr)
    result.pop("synthesised_so_far", None)
    synth_wall = time.perf_counter() - t0
    grasps = [g[: args.top_k] for g, _ in outs]
    seconds = [s for _, s in outs]
    per_object = {
        o.name: {"family": o.family, "grasps": len(g), "kinds": [x.meta["kind"] for x in g], "synth_s": round(s, 3)}
        for o, (g, s) in zip(objects, outs)
    }
    result.update(
        stage="synthesised",
        synth_workers=workers,
        synth_wall_seconds=round(synth_wall, 2),
        synth_seconds_per_object={"mean": round(statistics.mean(seconds), 3), "median": round(statistics.median(seconds), 3),
                                  "max": round(max(seconds), 3)},
        synth_wall_per_object=round(synth_wall / len(objects), 3),
        objects_with_grasps=sum(1 for g in grasps if g),
        per_object=per_object,
    )
    _write(args.out, result)

    spec = load_humanoid_spec()
    lift = LiftTestCfg(**{"cone": args.cone, "impratio": args.impratio, **cfg_overrides(LiftTestCfg, args.lift, "--lift")})
    worlds = sum(len(g) for g in grasps)
    if args.lift_after:
        waited = time.perf_counter()
        while not os.path.exists(args.lift_after):
            if time.perf_counter() - waited > args.lift_wait_max:
                print(f"[pregrasp_holds] {args.lift_after} did not appear within {args.lift_wait_max:.0f} s; "
                      "starting the lift test anyway", flush=True)
                result["lift_wait_timed_out"] = True
                break
            time.sleep(1.0)
        result["lift_waited_s"] = round(time.perf_counter() - waited, 1)
    t0 = time.perf_counter()
    res = lift_test(objects, grasps, spec, lift, device=args.device) if worlds else []
    lift_seconds = time.perf_counter() - t0
    # check the workload before reporting its time: one result per world, every world finite
    if len(res) != worlds:
        raise SystemExit(f"lift test returned {len(res)} results for {worlds} worlds")
    nonfinite = sum(1 for r in res if not r.finite)
    held_by_obj: dict[int, list[bool]] = defaultdict(list)
    for r in res:
        held_by_obj[r.object_index].append(r.held)
        g = grasps[r.object_index][r.grasp_index]
        entry = per_object[objects[r.object_index].name]
        entry.setdefault("held", []).append(r.held)
        entry.setdefault("lift_m", []).append(round(r.lift_m, 4))
        entry.setdefault("slip_m", []).append(round(r.slip_m, 4) if math.isfinite(r.slip_m) else None)
        entry.setdefault("held_kinds", []).append(g.meta["kind"] if r.held else None)
    ok = [any(held_by_obj.get(i, [])) for i in range(len(objects))]
    fam_total: dict[str, int] = defaultdict(int)
    fam_ok: dict[str, int] = defaultdict(int)
    for o, good in zip(objects, ok):
        fam_total[o.family] += 1
        fam_ok[o.family] += int(good)
    share = sum(ok) / max(1, len(objects))
    result.update(
        stage="done",
        lift_worlds=worlds,
        lift_seconds=round(lift_seconds, 2),
        lift_cfg=asdict(lift),
        nonfinite_worlds=nonfinite,
        grasps_held=sum(r.held for r in res),
        share_objects_held=round(share, 4),
        goal_met=share >= 0.9,
        per_family={f: {"objects": fam_total[f], "held": fam_ok[f]} for f in sorted(fam_total)},
        objects_without_hold=[o.name for o, good in zip(objects, ok) if not good],
    )
    _write(args.out, result)
    return result


def main(argv=None) -> int:
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    args = parse_args(argv)
    r = run(args)
    print(f"{r['objects']} objects of {args.set}/{args.split}: synthesis {r['synth_seconds_per_object']['mean']:.2f} s per "
          f"object (mean; {r['synth_wall_per_object']:.2f} s wall per object with {r['synth_workers']} workers), "
          f"{r['objects_with_grasps']} with grasps")
    print(f"lift test: {r['lift_worlds']} worlds in {r['lift_seconds']:.1f} s on {args.device} "
          f"({r['nonfinite_worlds']} non-finite); {r['grasps_held']} grasps held")
    print(f"objects with a grasp that holds: {100 * r['share_objects_held']:.1f}% (goal >= 90%: "
          f"{'met' if r['goal_met'] else 'not met'})")
    for fam, d in r["per_family"].items():
        print(f"  {fam:<12} {d['held']:>3}/{d['objects']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
