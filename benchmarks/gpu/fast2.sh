#!/usr/bin/env bash
# Second short call: env throughput vs physics, PPO samples/s, the object set at rest.
set -uo pipefail
. benchmarks/gpu/env.sh
python benchmarks/objects_rest.py --device cuda:0 --json "$OUT/objects_rest.json" 2>&1 | tail -8 | tee "$OUT/objects_rest.txt"
python -m benchmarks.env --envs 1024 4096 --steps 50 --objects 16 --train-envs 4096 --train-iterations 2 \
  --device cuda:0 --out "$OUT/env.jsonl" 2>&1 | grep -E '^\{|Error' | cut -c1-600
