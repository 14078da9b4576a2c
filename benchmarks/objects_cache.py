"""How long does building an object set's cache take on this machine's CPU, and is the warm load exact?

Builds the set into a fresh, temporary cache folder (or ``--cache DIR``), in parallel over the CPU cores,
then loads it again from the cache, checks that every object came back identical and within the part
limits, and reports cold and warm times, per-family build times and the slowest objects.

    python benchmarks/objects_cache.py                      # the whole procedural set
    python benchmarks/objects_cache.py --limit 28 --workers 2
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from collections import defaultdict
from pathlib import Path


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--set", default="procedural", help="object set (default procedural)")
    p.add_argument("--split", default="all", choices=("train", "val", "test", "all"))
    p.add_argument("--limit", type=int, default=0, help="at most this many objects, round-robin over families (0: all)")
    p.add_argument("--workers", type=int, default=None, help="build processes (default: one per core)")
    p.add_argument("--cache", metavar="DIR", help="cache folder (default: a fresh temporary one, removed afterwards)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON")
    return p.parse_args(argv)


def run(args: argparse.Namespace) -> dict:
    # the cache root must be chosen before anything reads it (worker processes inherit the variable)
    tmp = None if args.cache else tempfile.TemporaryDirectory(prefix="omnigrasp-cache-")
    os.environ["OMNIGRASP_CACHE"] = args.cache or tmp.name
    import numpy as np

    from omnigrasp.objects import build_objects, object_sources, round_robin

    sources = object_sources(args.set, args.split)
    if args.limit:
        sources = round_robin(sources, args.limit)
    cold = build_objects(sources, workers=args.workers, progress=True, desc=f"build {args.set}/{args.split}")
    warm = build_objects(sources, workers=args.workers, progress=False)
    # check before reporting a time: everything built, came back from the cache identical and in limits
    problems = [f"{k}: {v}" for k, v in cold.failures.items()]
    if warm.built or warm.cached != len(sources) - len(cold.failures):
        problems.append(f"warm load rebuilt {warm.built} and read {warm.cached} of {len(sources)}")
    for a, b in zip(cold.assets, warm.assets):
        if a is None or b is None:
            continue
        same = (len(a.hulls) == len(b.hulls) and all(np.array_equal(x, y) for x, y in zip(a.hulls, b.hulls))
                and np.array_equal(a.vertices, b.vertices) and np.array_equal(a.faces, b.faces) and np.array_equal(a.bps, b.bps))
        if not same:
            problems.append(f"{a.name}: warm copy differs from the built one")
        if a.hull_count > 32 or max(len(h) for h in a.hulls) > 72 or a.bps.shape != (512,) or not np.isfinite(a.bps).all():
            problems.append(f"{a.name}: {a.hull_count} parts, up to {max(len(h) for h in a.hulls)} vertices, code {a.bps.shape}")
    fam_time: dict[str, float] = defaultdict(float)
    fam_count: dict[str, int] = defaultdict(int)
    family = {s.name: s.family for s in sources}
    for name, sec in cold.build_seconds.items():
        fam_time[family[name]] += sec
        fam_count[family[name]] += 1
    assets = [a for a in warm.assets if a is not None]
    result = {
        "set": args.set, "split": args.split, "objects": len(sources), "built": cold.built, "failed": len(cold.failures),
        "workers": args.workers or os.cpu_count(), "cpu_count": os.cpu_count(),
        "cold_build_s": round(cold.seconds, 2), "warm_load_s": round(warm.seconds, 3),
        "warm_load_ms_per_object": round(1e3 * warm.seconds / max(1, len(assets)), 3),
        "process_cpu_s_total": round(sum(cold.build_seconds.values()), 2),
        "per_family_s": {k: {"objects": fam_count[k], "total_s": round(v, 2), "mean_s": round(v / fam_count[k], 3)} for k, v in fam_time.items()},
        "slowest": [{"name": k, "s": round(v, 2)} for k, v in sorted(cold.build_seconds.items(), key=lambda kv: -kv[1])[:5]],
        "parts_total": sum(a.hull_count for a in assets),
        "cache_bytes": sum(p.stat().st_size for p in (Path(os.environ["OMNIGRASP_CACHE"]) / "objects").glob("*.npz")),
        "problems": problems,
    }
    if tmp is not None:
        tmp.cleanup()
    return result


def report(r: dict) -> str:
    lines = [
        f"objects_cache: {r['set']}/{r['split']}: {r['built']} of {r['objects']} objects built in {r['cold_build_s']} s "
        f"with {r['workers']} worker(s) on {r['cpu_count']} CPU cores ({r['process_cpu_s_total']} s of processing summed); "
        f"warm load {r['warm_load_s']} s ({r['warm_load_ms_per_object']} ms/object), identical",
        f"{r['parts_total']} convex parts, {r['cache_bytes'] / 1e6:.1f} MB on disk",
        "per family (mean s/object): " + ", ".join(f"{k} {v['mean_s']}" for k, v in r["per_family_s"].items()),
        "slowest: " + ", ".join(f"{s['name']} {s['s']} s" for s in r["slowest"]),
    ]
    lines += [f"  PROBLEM {p}" for p in r["problems"]]
    return "\n".join(lines)


def main(argv=None) -> int:
    args = parse_args(argv)
    result = run(args)
    print(report(result))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
        print(f"wrote {args.json}")
    return 1 if result["problems"] else 0


if __name__ == "__main__":
    sys.exit(main())
