#!/usr/bin/env bash
# Issue 8, on a machine of several GPUs (nvidia-h100-x2 or larger), after the bundle call: samples/s of grasp
# training on 1, 2 and (where there are) 4 and 8 GPUs, with the scaling efficiency against one GPU.
set -uo pipefail
. benchmarks/gpu/env.sh
export NCCL_NVLS_ENABLE=0 TORCH_SYMM_MEM_DISABLE_MULTICAST=1 NVSHMEM_DISABLE_NVLS=1
n=$(nvidia-smi -L | wc -l)
counts="1 2"; [ "$n" -ge 4 ] && counts="$counts 4"; [ "$n" -ge 8 ] && counts="$counts 8"
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
python -m benchmarks.train_scaling --gpus $counts --envs 4096 --iterations 5 --out "$OUT/scaling.jsonl" 2>&1 | grep -E '^\{|failed|Error' | tail -20
