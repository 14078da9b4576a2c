#!/usr/bin/env bash
# The paper's key ablation at equal wall-clock: latent (PULSE-X) against joint actions, same objects and seed.
set -uo pipefail
. benchmarks/gpu/env.sh
MIN=${MIN:-4}
python -m benchmarks.ablation_latent_vs_joint --device cuda:0 --envs 4096 --objects 8 --minutes "$MIN" --out "$OUT/ablation" 2>&1 \
  | grep -E '^\{|Error|error|wall' | tail -20
rm -rf "$OUT/ablation/latent" "$OUT/ablation/joint"
