#!/usr/bin/env bash
# Learning evidence: a time-boxed grasp training run (lift protocol, a handful of procedural objects).
set -uo pipefail
. benchmarks/gpu/env.sh
MIN=${MIN:-7}
python -m benchmarks.learn_grasp --device cuda:0 --envs 4096 --objects 8 --protocol lift --minutes "$MIN" --out "$OUT/learn" 2>&1 \
  | grep -E '^\{|"iterations"|wall_s|Error|error' | tail -20
rm -rf "$OUT/learn/tb" "$OUT/learn/model_final.pt"
