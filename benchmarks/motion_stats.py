"""Statistics of the procedural motion set (or an AMASS folder): size, generation time, plausibility.

Generates the default procedural set (400 clips, about 1.2 h at 30 Hz), loads it into a MotionLib,
measures it with ``check_motion_lib`` and prints per-kind totals, the plausibility numbers and the
time of each stage; with ``--amass FOLDER`` it reads AMASS-format SMPL-X files instead and adds the
retargeting (clamping) statistics. Every time is reported only after its result was checked.

    python benchmarks/motion_stats.py                      # the default set
    python benchmarks/motion_stats.py --save runs/motion/procedural.pt --json runs/motion/stats.json
    python benchmarks/motion_stats.py --amass ~/data/AMASS/GRAB --device cuda:0
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import torch

from omnigrasp.motion import (
    MotionLib,
    ProceduralMotionCfg,
    check_motion_lib,
    generate_procedural_motions,
    read_amass_folder,
)
from omnigrasp.sim import load_humanoid_spec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the procedural set")
    ap.add_argument("--clips", type=int, default=ProceduralMotionCfg().clip_count, help="procedural clip count")
    ap.add_argument("--amass", type=Path, default=None, help="read this folder of AMASS-format SMPL-X .npz instead")
    ap.add_argument("--device", default="cpu", help="device of the motion library")
    ap.add_argument("--stride", type=int, default=3, help="check self-penetration on every n-th frame")
    ap.add_argument("--root-smoothing", type=float, default=ProceduralMotionCfg().root_smoothing_frames,
                    help="σ of the pelvis path's low-pass [frames] (0: off)")
    ap.add_argument("--save", type=Path, default=None, help="write the library to this .pt file")
    ap.add_argument("--json", type=Path, default=None, help="write the statistics to this JSON file")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 avoids hand-off overhead on shared cores)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)

    spec = load_humanoid_spec()
    out: dict = {"device": args.device}
    t0 = time.perf_counter()
    if args.amass is None:
        cfg = ProceduralMotionCfg(seed=args.seed, clip_count=args.clips, root_smoothing_frames=args.root_smoothing)
        clips = generate_procedural_motions(cfg, spec=spec, progress=True)
        source = f"procedural (seed {args.seed}, pelvis low-pass σ {args.root_smoothing:g} frames)"
    else:
        res = read_amass_folder(args.amass, spec=spec)
        clips = res.clips
        source = f"AMASS folder {args.amass}"
        out["amass_failures"] = [[str(p), msg] for p, msg in res.failures]
        for p, msg in res.failures:
            print(f"skipped {p}: {msg}")
    t_make = time.perf_counter() - t0
    if not clips or not all(torch.isfinite(c.dof_pos).all() and torch.isfinite(c.root_pos).all() for c in clips):
        raise SystemExit(f"{source}: no clips, or non-finite values; nothing to report")

    t0 = time.perf_counter()
    lib = MotionLib(clips, spec=spec, device=args.device)
    t_lib = time.perf_counter() - t0
    assert lib.frame_count == sum(c.frame_count for c in clips)

    t0 = time.perf_counter()
    report = check_motion_lib(lib, penetration_stride=args.stride)
    t_check = time.perf_counter() - t0

    # batched sampling throughput: 4096 worlds per call
    gen = torch.Generator(device=lib.device).manual_seed(0)
    ids, times = lib.sample(4096, generator=gen)
    frame = lib.sample_frame(ids, times)
    assert torch.isfinite(frame.body_pos).all()
    if lib.device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    reps = 20
    for _ in range(reps):
        frame = lib.sample_frame(ids, times)
    if lib.device.type == "cuda":
        torch.cuda.synchronize()
    t_sample = (time.perf_counter() - t0) / reps

    kinds = Counter(c.kind for c in clips)
    hours = Counter()
    for c in clips:
        hours[c.kind] += c.duration / 3600.0
    print(f"\n{source}: {len(clips)} clips, {report.hours:.3f} h, {report.frames} frames at 30 Hz")
    print(f"{'kind':12s} {'clips':>6s} {'hours':>7s}")
    for k in sorted(kinds):
        print(f"{k:12s} {kinds[k]:6d} {hours[k]:7.3f}")
    print("\nplausibility:")
    print("\n".join("  " + line for line in report.lines()))
    if args.amass is not None:
        rep = [c.report for c in clips if c.report is not None]
        frac = sum(r.clamped_fraction for r in rep) / len(rep)
        worst = max(rep, key=lambda r: r.clamped_max)
        print(f"\nclamping: mean fraction {frac:.4f}; largest {worst.clamped_max:.3f} rad at {worst.worst_dof} in {worst.source}")
        out["clamped_fraction_mean"] = frac
    print(
        f"\ntimes: make {t_make:.1f} s, library {t_lib:.1f} s ({args.device}), checks {t_check:.1f} s, "
        f"sample_frame(4096) {t_sample * 1e3:.2f} ms"
    )
    out.update(
        source=source,
        kinds={k: {"clips": kinds[k], "hours": hours[k]} for k in kinds},
        plausibility=report.__dict__,
        seconds={"make": t_make, "library": t_lib, "checks": t_check, "sample_frame_4096": t_sample},
    )
    if args.save is not None:
        print(f"library written to {lib.save(args.save)}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=1))
        print(f"statistics written to {args.json}")


if __name__ == "__main__":
    main()
