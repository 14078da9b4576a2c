# Sourced by the GPU scripts: where Python finds the bundle and where caches go on the device machine.
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 OMNIGRASP_CACHE=/tmp/ogcache
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT"
export GIT_PYTHON_REFRESH=quiet
export WARP_CACHE_PATH=/tmp/wpcache  # the kernels suite (python -m benchmarks run kernels) unpacks the CPU-prebuilt kernels here
# objects and pre-grasps carried in the call (.ogc), else built into the cache above
if [ -d .ogc ]; then export OMNIGRASP_CACHE=$PWD/.ogc; fi
