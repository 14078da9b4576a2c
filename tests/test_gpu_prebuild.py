"""The CPU-side prebuild of CUDA kernels (benchmarks/gpu/aot): a CPU launch leaves the cubin a GPU launch looks up."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import json
import warp as wp

@wp.kernel
def scale(a: wp.array(dtype=float)):
    a[wp.tid()] = 2.0 * a[wp.tid()]

@wp.kernel
def tiled_sum(a: wp.array2d(dtype=float), out: wp.array(dtype=float)):
    i = wp.tid()
    t = wp.tile_load(a[i], shape=8)
    wp.tile_store(out, wp.tile_sum(t), offset=i)

a = wp.ones(4, device="cpu")
wp.launch(scale, 4, inputs=[a], device="cpu")
b = wp.ones((2, 8), device="cpu")
s = wp.zeros(2, device="cpu")
wp.launch_tiled(tiled_sum, dim=[2], inputs=[b, s], block_dim=64, device="cpu")
print("RESULT=" + json.dumps({
    "cache": wp.config.kernel_cache_dir,
    "scale": [scale.module.get_module_identifier(256), scale.module.get_module_identifier(1)],
    "tiled": [tiled_sum.module.get_module_identifier(64), tiled_sum.module.get_module_identifier(1)],
    "values": [a.numpy().tolist(), s.numpy().tolist()],
}))
"""


def _run(tmp_path: Path, arch: str | None) -> dict:
    script = tmp_path / "kernels.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, WARP_CACHE_PATH=str(tmp_path / "cache"))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "benchmarks" / "gpu" / "aot"), env.get("PYTHONPATH", "")])
    env.pop("OMNIGRASP_AOT_ARCH", None)
    if arch:
        env["OMNIGRASP_AOT_ARCH"] = arch
    proc = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT="))
    out = json.loads(line[len("RESULT=") :])
    out["stderr"] = proc.stderr
    return out


def test_cpu_launch_prebuilds_the_cuda_variant_a_gpu_launch_loads(tmp_path):
    out = _run(tmp_path, "90")
    cache = Path(out["cache"])
    assert out["values"] == [[2.0] * 4, [8.0, 8.0]]  # the CPU run itself is unchanged
    for cuda_id, cpu_id in (out["scale"], out["tiled"]):
        assert cuda_id != cpu_id  # the block size is part of the hash: CPU (1) and CUDA variants differ
        # a CUDA launch (block 256, or the 64 that launch_tiled asked for) finds its cubin and metadata here
        assert (cache / cuda_id / f"{cuda_id}.sm90.cubin").stat().st_size > 0
        assert (cache / cuda_id / f"{cuda_id}.meta").is_file()
        assert not (cache / cpu_id / f"{cpu_id}.sm90.cubin").exists()
    assert "[aot] sm_90: 2 modules built, 0 failed" in out["stderr"]


def test_without_the_variable_nothing_is_prebuilt(tmp_path):
    out = _run(tmp_path, None)
    assert out["values"] == [[2.0] * 4, [8.0, 8.0]]
    assert not list(Path(out["cache"]).rglob("*.cubin"))
    assert "[aot]" not in out["stderr"]
