"""A results file for a span of a kept training run: throughput and the last iteration's task metrics, read from
``checkpoints/<run>/curves.jsonl`` (what keep_training_state.py accumulated over the device calls).

    python -m benchmarks.training_summary checkpoints/grasp_lift8 --first 280 --last 649 \\
        --device "NVIDIA H200" --commit e9528a0 --command "MIN=7 bash benchmarks/gpu/train_grasp.sh" \\
        --out benchmarks/results/h200_2026-12-25/grasp_training_280_649.json

``samples_per_s`` is the span's samples over its summed iteration times (collection + update, without the calls' start
or the checkpoint writes); the span may cover several calls on the same card.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

LAST_KEYS = ("/reward/total", "/task/contact_rate", "/metrics/succ_grasp", "/metrics/succ_grasp_plain_start",
             "/metrics/succ_grasp_pregrasp_start", "/metrics/succ_traj", "/metrics/succ_traj_plain_start",
             "/metrics/succ_traj_pregrasp_start")


def summarize(run: Path, first: int, last: int) -> dict:
    """Throughput and last metrics of iterations ``first``–``last`` (inclusive) of ``run``'s curves."""
    curves = run / "curves.jsonl"
    if not curves.is_file():
        raise SystemExit(f"{curves}: no curves; keep a device call first (benchmarks/gpu/keep_training_state.py)")
    rows = [json.loads(line) for line in curves.read_text().splitlines() if line.strip()]
    span = [r for r in rows if first <= r["iteration"] <= last]
    if not span:
        have = f"{rows[0]['iteration']}–{rows[-1]['iteration']}" if rows else "none"
        raise SystemExit(f"{curves}: no iterations in {first}–{last} (it has {have})")
    before = [r for r in rows if r["iteration"] < span[0]["iteration"]]
    if before:
        start = before[-1]["samples"]
    elif len(span) > 1:  # a run started from another run's state (FROM=): its first record counts the other's samples
        start = span[0]["samples"] - (span[1]["samples"] - span[0]["samples"])
    else:
        raise SystemExit(f"{curves}: one iteration and no record before it: its samples cannot be told apart")
    samples = span[-1]["samples"] - start
    seconds = sum(r["iteration_s"] for r in span)
    return {
        "iterations": len(span),
        "first_iteration": span[0]["iteration"],
        "last_iteration": span[-1]["iteration"],
        "samples": samples,
        "samples_total": span[-1]["samples"],
        "training_wall_s": round(seconds, 2),
        "samples_per_s": round(samples / seconds, 0),
        "median_iteration_s": round(statistics.median(r["iteration_s"] for r in span), 4),
        "last": {k: span[-1][k] for k in LAST_KEYS if k in span[-1]},
    }


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="checkpoints/<run> with curves.jsonl")
    p.add_argument("--first", type=int, required=True)
    p.add_argument("--last", type=int, required=True)
    p.add_argument("--device", required=True, help="the card the span ran on (the calls' device.txt)")
    p.add_argument("--commit", required=True)
    p.add_argument("--command", required=True, help="the device command of the span's calls")
    p.add_argument("--date", default=time.strftime("%Y-%m-%d"))
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    record = {"what": f"grasp training iterations {args.first}–{args.last} of {args.run}", "device": args.device,
              "commit": args.commit, "date": args.date, "command": args.command,
              **summarize(args.run, args.first, args.last)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
