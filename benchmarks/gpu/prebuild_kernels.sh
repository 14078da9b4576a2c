#!/usr/bin/env bash
# Prebuild, on this CPU machine, the CUDA kernels that the GPU suites (python -m benchmarks run) would compile on
# their first launch (~3 minutes of a cold H100 before its first figure). Each suite runs here on the CPU at a few worlds,
# with aot/sitecustomize.py compiling every Warp module it loads for sm_$ARCH as well; the cubins and their
# metadata go into one archive that the device call unpacks into its Warp kernel cache (WARP_CACHE_PATH of
# env.sh). Modules that only a CUDA run builds (other block sizes, GPU-only code paths, world-count
# specialisations) still compile there. Same Warp/Newton/MuJoCo-Warp versions on both sides, or nothing matches.
#   bash benchmarks/gpu/prebuild_kernels.sh            # writes .wkc/kernels.tar.xz (git-ignored), ~35 min on 2 cores from an empty kernel cache
set -euo pipefail
ARCH=${ARCH:-90}
OUT_TAR=${OUT_TAR:-.wkc/kernels.tar.xz}
export OMNIGRASP_AOT_ARCH=$ARCH PYTHONPATH=$PWD/benchmarks/gpu/aot:$PWD${PYTHONPATH:+:$PYTHONPATH}
run() {
  echo "[prebuild] $*"
  "$@" 2>&1 >/dev/null | grep -E '^\[aot\]|Error' || true
}
# the default (the gather factorisation, fused launch: it asks for the CUDA block size on CPU as well), then
# MuJoCo-Warp's own factorisation and the gather's launch per level
run python -m benchmarks.physics --envs 4 --steps 2 --device cpu
run python -m benchmarks.physics --envs 4 --steps 2 --device cpu --integrator implicit --substeps 2
run python -m benchmarks.physics --envs 4 --steps 2 --device cpu --integrator implicitfast --substeps 4
run python -m benchmarks.physics --envs 4 --steps 2 --device cpu --no-gather-factorisation
OMNIGRASP_LDL_LAUNCH=levels run python -m benchmarks.physics --envs 4 --steps 2 --device cpu
run python -m benchmarks.env --envs 16 --steps 2 --objects 16 --train-envs 16 --train-iterations 1 --device cpu
run python benchmarks/objects_rest.py --device cpu --duration 0.02 --settle 0.01
run python benchmarks/pregrasp_holds.py --device cpu --limit 12 --workers 2
run python -m benchmarks.ablation_latent_vs_joint --device cpu --envs 8 --objects 8 --minutes 0.4 --small-net \
  --out /tmp/prebuild_ablation
run python -m benchmarks.prior_train --device cpu --envs 8 --clips 8 --minutes 0.6 --bc-iterations 1 \
  --out /tmp/prebuild_prior.pt --work /tmp/prebuild_prior
cache=$(python -c "import warp as wp; wp.init(); print('CACHE=' + wp.config.kernel_cache_dir)" 2>/dev/null | sed -n 's/^CACHE=//p')
mkdir -p "$(dirname "$OUT_TAR")"
# each cubin with its module's metadata (every sm_$ARCH cubin the cache holds), under the cache's Warp-version
# folder, so that unpacking into a WARP_CACHE_PATH puts them where that Warp version looks
base=$(dirname "$cache")
(cd "$base" && find "$(basename "$cache")" -name "*.sm${ARCH}.cubin" | while read -r f; do echo "$f"; echo "${f%.sm${ARCH}.cubin}.meta"; done) \
  | tar -C "$base" -cJf "$OUT_TAR" -T -
echo "[prebuild] $(tar -tJf "$OUT_TAR" | grep -c cubin) modules for sm_$ARCH in $OUT_TAR ($(du -h "$OUT_TAR" | cut -f1))"
