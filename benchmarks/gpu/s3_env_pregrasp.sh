#!/usr/bin/env bash
# Full env throughput vs physics-only, PPO samples/s at 4096 worlds, and the pre-grasps of the procedural set
# in the floating-hand lift test.
set -uo pipefail
. benchmarks/gpu/env.sh
python -m benchmarks.env --envs 4096 1024 8192 --steps 60 --objects 16 --train-envs 4096 --train-iterations 3 \
  --device cuda:0 --out "$OUT/env.jsonl" 2>&1 | grep -E '^\{|Error|error' | cut -c1-300
python benchmarks/pregrasp_holds.py --device cuda:0 --out "$OUT/pregrasp_holds.json" 2>&1 | grep -v '^Module' | tail -30 | tee "$OUT/pregrasp_holds.txt"
