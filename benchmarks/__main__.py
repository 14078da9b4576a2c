"""Named benchmark suites for the GPU machine: ``python -m benchmarks run SUITE [SUITE ...] [options]``.

Each suite runs one or more of the benchmark scripts of this folder and writes its results into ``$OUT`` as they
come, so a device call cut off at its time limit still brings back every suite that finished (and the lines of the
one that was running). On the device machine, after the bundle call of ``../shared/hooks/device-bundle``:

    . benchmarks/gpu/env.sh && python -m benchmarks run kernels physics env train | tee $OUT/log.txt
    python -m benchmarks list                  # every suite, one line each
    python -m benchmarks run --dry-run ablation --minutes 16 --modes latent   # the commands, not run

``benchmarks/gpu/env.sh`` puts the bundle on ``PYTHONPATH`` and sets ``OUT`` and the caches; ``kernels`` first
unpacks the Warp kernels prebuilt on CPU (``benchmarks/gpu/prebuild_kernels.sh``, carried as ``.wkc``) and
``kernels-count`` last counts what still compiled on the machine. benchmarks/README.md lists the suites with the
lettered stages of the former ``benchmarks/gpu/s3_all.sh`` they replace.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shlex
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

KERNELS = Path(".wkc/kernels.tar.xz")
"""The archive of CUDA kernels prebuilt on CPU (``benchmarks/gpu/prebuild_kernels.sh``)."""
RESULT_LINES = r"^\{|Error|error"
"""What a suite shows and keeps of a script's output: its JSON records and its errors."""


@dataclass(kw_only=True)
class Call:
    """One device call's settings, shared by the suites it runs."""

    out: Path
    """Where results go (``$OUT``)."""
    device: str = "cuda:0"
    """Device of every benchmark."""
    minutes: float = 6.0
    """ablation: each mode trains for half of this, whatever their number [min]."""
    modes: str = "latent,delta,absolute"
    """ablation: the action modes, in order."""
    prior: str | None = None
    """ablation: the prior file of the latent mode (None: the shipped one)."""
    resume: bool = False
    """ablation: continue each mode from its checkpoint in the work folder."""
    ppo: str = ""
    """ablation: PPOCfg overrides, FIELD=VALUE[,FIELD=VALUE]."""
    prior_minutes: float = 4.0
    """prior: PHC-X + PULSE-X training minutes in all [min]."""
    workers: int | None = None
    """lift-test: synthesis processes (None: one per core, at most 16)."""
    lift_after: str | None = None
    """lift-test: wait for this file before the lift test (``mark-timed`` touches /tmp/timed.done)."""
    train_iterations: int = 3
    """train-rnn: timed training iterations per variant."""
    limits: tuple[int, ...] = ()
    """train-rnn: also time training at these solver iteration limits."""
    dry_run: bool = False
    """Print the commands instead of running them."""


def run(call: Call, cmd: list[str], *, keep: str | None = RESULT_LINES, drop: str | None = None,
        show_chars: int | None = None, out: str | None = None, mode: str = "a", tail: int | None = None,
        timeout: float | None = None, env: dict | None = None) -> None:
    """Run one benchmark command: show the output lines that match ``keep`` (and not ``drop``), cut to
    ``show_chars``, or only the last ``tail`` lines; append the kept lines to ``$OUT/out`` as they come."""
    print("$ " + " ".join(shlex.quote(c) for c in cmd), flush=True)
    if call.dry_run:
        return
    target = (call.out / out).open(mode) if out else None
    last = collections.deque(maxlen=tail) if tail else None
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, **(env or {})})
    timer = threading.Timer(timeout, proc.kill) if timeout else None
    if timer:
        timer.start()
    try:
        for line in proc.stdout:
            line = line.rstrip("\n")
            if (keep and not re.search(keep, line)) or (drop and re.search(drop, line)):
                continue
            if last is not None:
                last.append(line)
            else:
                print(line[:show_chars] if show_chars else line, flush=True)
            if target:
                target.write(line + "\n")
                target.flush()
        proc.wait()
    finally:
        if timer:
            timer.cancel()
        if target:
            target.close()
    for line in last or ():
        print(line, flush=True)


class Copier:
    """Copy files into ``$OUT`` every 15 s while a long suite runs, so a call cut off mid-training keeps them."""

    def __init__(self, call: Call, pairs: list[tuple[Path, Path]]):
        self.pairs, self.stop = pairs, threading.Event()
        self.thread = None if call.dry_run else threading.Thread(target=self._loop, daemon=True)

    def copy(self) -> None:
        for src, dst in self.pairs:
            if src.exists():
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy(src, dst)

    def _loop(self) -> None:
        while not self.stop.wait(15.0):
            self.copy()

    def __enter__(self):
        if self.thread:
            self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        if self.thread:
            self.thread.join()
            self.copy()


def _py(*args: str) -> list[str]:
    return [sys.executable, *args]


def _physics(call: Call, *args: str) -> list[str]:
    return _py("-m", "benchmarks.physics", "--device", call.device, "--json", *args)


def _env(call: Call, *args: str) -> list[str]:
    return _py("-m", "benchmarks.env", "--device", call.device, *args)


def _cubins() -> int:
    return sum(1 for _ in Path(os.environ.get("WARP_CACHE_PATH", "/tmp/wpcache")).rglob("*.cubin"))


# ------------------------------------------------------------------------------------------------- the suites
def kernels(call: Call) -> None:
    """Unpack the CUDA kernels prebuilt on CPU into the Warp cache (run it first)."""
    cache = Path(os.environ.get("WARP_CACHE_PATH", "/tmp/wpcache"))
    if call.dry_run:
        print(f"$ tar -xJf {KERNELS} -C {cache}")
        return
    if not KERNELS.exists():
        print(f"no {KERNELS}; the kernel cache holds {_cubins()} modules")
        return
    cache.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-xJf", str(KERNELS), "-C", str(cache)], check=True)
    line = f"prebuilt kernels: {_cubins()} modules"
    print(line)
    (call.out / "kernels.txt").write_text(line + "\n")


def kernels_count(call: Call) -> None:
    """Count the Warp cache's CUDA modules against the prebuilt ones (run it last)."""
    if call.dry_run:
        print(f"$ count the *.cubin files in {os.environ.get('WARP_CACHE_PATH', '/tmp/wpcache')}")
        return
    line = f"kernel cache now: {_cubins()} modules"
    print(line)
    with (call.out / "kernels.txt").open("a") as f:
        f.write(line + "\n")


def smoke(call: Call) -> None:
    """The device's Python packages and a 64-world physics run (does the bundle work here?)."""
    run(call, _py("-c", "import importlib.util as u; print({n: bool(u.find_spec(n)) for n in ('torch', 'warp', "
                  "'newton', 'mujoco_warp', 'rsl_rl', 'tensordict', 'trimesh', 'coacd', 'pxr')})"),
        keep=None, out="smoke.txt")
    run(call, _physics(call, "--envs", "64", "--steps", "5"), out="smoke.txt")


def physics(call: Call) -> None:
    """Physics-only throughput of standing humanoids at 4096/1024/8192 worlds, with the kernel profile."""
    run(call, _physics(call, "--steps", "60", "--envs", "4096", "1024", "8192", "--profile"), keep=r"^\{|Error",
        out="physics.jsonl")


def physics_variants(call: Call) -> None:
    """Physics at 4096 worlds with 1 substep, 4 solver iterations, no self-collision and njmax 200."""
    for variant in (["--substeps", "1"], ["--iterations", "4", "--ls-iterations", "4"], ["--no-self-collision"],
                    ["--njmax", "200"]):
        run(call, _physics(call, "--envs", "4096", "--steps", "200", *variant), keep=r"^\{|Error",
            out="physics_variants.jsonl")


def integrators(call: Call) -> None:
    """Physics at 4096 worlds with implicit at 120 Hz and implicitfast at 240 Hz (the integrator baselines)."""
    run(call, _physics(call, "--steps", "60", "--envs", "4096", "--integrator", "implicit", "--substeps", "2"),
        keep=r"^\{|Error", out="physics.jsonl")
    run(call, _physics(call, "--steps", "60", "--envs", "4096", "--integrator", "implicitfast", "--substeps", "4"),
        keep=r"^\{|Error", out="physics.jsonl")


def factorisation(call: Call) -> None:
    """The gather factorisation against MuJoCo-Warp's at 4096 worlds: physics, then env and training fp32/TF32."""
    run(call, _physics(call, "--steps", "30", "--envs", "4096"), keep=r"^\{|Error", out="physics_factorisation.jsonl")
    run(call, _physics(call, "--steps", "30", "--envs", "4096", "--no-gather-factorisation"), keep=r"^\{|Error",
        out="physics_factorisation.jsonl")
    run(call, _env(call, "--envs", "4096", "--steps", "30", "--objects", "16", "--train-envs", "4096",
                   "--train-iterations", "2", "--train-ppo", "tf32_matmul=false", "--train-ppo", "tf32_matmul=true",
                   "--out", str(call.out / "env_factorisation.jsonl")), show_chars=400)


def factorisation_profile(call: Call) -> None:
    """The same with the gather's kernel profile, env and training on its states, and its per-level launch."""
    out = "physics_factorisation_profile.jsonl"
    run(call, _physics(call, "--envs", "4096", "--steps", "60", "--no-gather-factorisation"), keep=r"^\{|Error", out=out)
    run(call, _physics(call, "--envs", "4096", "--steps", "60", "--profile"), keep=r"^\{|Error", out=out)
    run(call, _env(call, "--envs", "4096", "--steps", "60", "--objects", "16", "--profile", "5", "--train-envs", "4096",
                   "--train-iterations", "3", "--train-ppo", "tf32_matmul=false", "--train-ppo", "tf32_matmul=true",
                   "--out", str(call.out / "env_factorisation_profile.jsonl")), show_chars=400)
    run(call, _physics(call, "--envs", "4096", "--steps", "60"), keep=r"^\{|Error", out=out,
        env={"OMNIGRASP_LDL_LAUNCH": "levels"})


def env(call: Call) -> None:
    """The grasp env against its own physics on the same states at 4096/1024/8192 worlds."""
    run(call, _env(call, "--envs", "4096", "1024", "8192", "--steps", "30", "--objects", "16",
                   "--out", str(call.out / "env.jsonl")), show_chars=300)


def train(call: Call) -> None:
    """The env and PPO training at 4096 worlds at the shipped defaults, then one profiled PPO update."""
    run(call, _env(call, "--envs", "4096", "--steps", "20", "--objects", "16", "--train-envs", "4096",
                   "--train-iterations", "5", "--train-profile", "--out", str(call.out / "env_train.jsonl")),
        show_chars=600)


def train_rnn(call: Call) -> None:
    """Training at 4096 worlds: the defaults, the unwidened RNN input and rsl-rl's RNNModel, each profiled."""
    run(call, _env(call, "--envs", "64", "--steps", "5", "--objects", "16", "--train-envs", "4096",
                   "--train-iterations", str(call.train_iterations), "--train-ppo", "", "--train-ppo",
                   "rnn_input_align=1", "--train-ppo", "recurrent_update=masked", "--train-profile",
                   "--out", str(call.out / "env_train_rnn.jsonl")), show_chars=600)
    for limit in call.limits:
        run(call, _env(call, "--envs", "64", "--steps", "5", "--objects", "16", "--iterations", str(limit),
                       "--ls-iterations", str(limit), "--train-envs", "4096", "--train-iterations", "3",
                       "--out", str(call.out / "env_train_rnn.jsonl")), show_chars=600)


def train_states(call: Call) -> None:
    """The env's kernel profile on training states, training fp32 and TF32, the env at solver limit 10."""
    out = str(call.out / "env_train_states.jsonl")
    run(call, _env(call, "--envs", "4096", "--steps", "60", "--objects", "16", "--profile", "5", "--train-envs",
                   "4096", "--train-iterations", "3", "--train-ppo", "tf32_matmul=false", "--train-ppo",
                   "tf32_matmul=true", "--out", out), show_chars=400)
    run(call, _env(call, "--envs", "4096", "--steps", "60", "--objects", "16", "--iterations", "10",
                   "--ls-iterations", "10", "--out", out), show_chars=400)


def ppo_update(call: Call) -> None:
    """PPO's update at 4096 worlds: HostLightPPO (the default) against rsl-rl's PPO."""
    run(call, _env(call, "--envs", "64", "--steps", "5", "--objects", "16", "--train-envs", "4096",
                   "--train-iterations", "3", "--train-ppo", "", "--train-ppo", "host_light_update=false",
                   "--out", str(call.out / "env_ppo_update.jsonl")), show_chars=400)


def objects_rest(call: Call) -> None:
    """The procedural set resting on the table, one world per object, one batch."""
    run(call, _py("benchmarks/objects_rest.py", "--device", call.device, "--json", str(call.out / "objects_rest.json")),
        keep=None, tail=6)


def lift_test(call: Call) -> None:
    """Pre-grasps of the procedural set synthesised and checked in the floating-hand lift test."""
    extra = (["--workers", str(call.workers)] if call.workers else []) + (
        ["--lift-after", call.lift_after] if call.lift_after else [])
    run(call, _py("benchmarks/pregrasp_holds.py", "--device", call.device, *extra, "--out",
                  str(call.out / "pregrasp_holds.json")), keep=None, drop=r"^Module", tail=25)


def mark_timed(call: Call) -> None:
    """Touch /tmp/timed.done: a lift-test beside the timed suites (--lift-after) starts its lift test then."""
    print("$ touch /tmp/timed.done")
    if not call.dry_run:
        Path("/tmp/timed.done").touch()


def ablation(call: Call) -> None:
    """Grasp training with latent against delta and absolute joint actions at equal wall-clock (the learning curves)."""
    work = Path("/tmp/ablation")  # stays on a warm machine: --resume continues each mode from its checkpoint there
    back = call.out / "ablation"
    cmd = _py("-m", "benchmarks.ablation_latent_vs_joint", "--device", call.device, "--envs", "4096", "--objects", "8",
              "--minutes", str(call.minutes), "--modes", call.modes, "--out", str(work))
    cmd += (["--prior", call.prior] if call.prior else []) + (["--resume"] if call.resume else []) + (
        ["--ppo", call.ppo] if call.ppo else [])
    with Copier(call, [(work / name, back / name) for name in ("curves.jsonl", "curves.png", "summary.json")]):
        run(call, cmd, tail=8)


def prior(call: Call) -> None:
    """The motion prior on the GPU: PHC-X imitation and PULSE-X distillation, written to $OUT/pulsex_gpu.pt."""
    work = Path("/tmp/prior_work")
    card = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"], capture_output=True,
                          text=True).stdout.splitlines()[:1] if shutil.which("nvidia-smi") else []
    label = f"GPU prior: {call.prior_minutes:g} minutes on one {card[0] if card else call.device}"
    with Copier(call, [(work / "curves.jsonl", call.out / "prior_curves.jsonl")]):
        run(call, _py("-m", "benchmarks.prior_train", "--device", call.device, "--envs", "4096", "--clips", "200",
                      "--minutes", f"{call.prior_minutes:g}", "--bc-iterations", "10", "--out",
                      str(call.out / "pulsex_gpu.pt"), "--work", str(work), "--label", label),
            keep=r"^\[prior_train\]|Error|error", tail=12)


def mining(call: Call) -> None:
    """Hard-negative mining: one env rebuild with a new assignment at 4096 worlds."""
    run(call, _py("-m", "benchmarks.mining_rebuild", "--envs", "4096", "--objects", "64", "--device", call.device),
        keep=r"^\{", out="mining.jsonl", mode="w")


def scaling(call: Call) -> None:
    """Training samples/s on 1, 2 (and 4, 8) GPUs of the machine, with the scaling efficiency."""
    count = len(subprocess.run(["nvidia-smi", "-L"], capture_output=True, text=True).stdout.splitlines()) if (
        shutil.which("nvidia-smi")) else 2
    gpus = ["1", "2"] + (["4"] if count >= 4 else []) + (["8"] if count >= 8 else [])
    run(call, _py("-m", "benchmarks.train_scaling", "--gpus", *gpus, "--envs", "4096", "--iterations", "5", "--out",
                  str(call.out / "scaling.jsonl")), keep=r"^\{|failed|Error", tail=20,
        env={"NCCL_NVLS_ENABLE": "0", "TORCH_SYMM_MEM_DISABLE_MULTICAST": "1", "NVSHMEM_DISABLE_NVLS": "1"})


SUITES = {f.__name__.replace("_", "-"): f for f in (
    kernels, kernels_count, smoke, physics, physics_variants, integrators, factorisation,
    factorisation_profile, env, train, train_rnn, train_states, ppo_update, objects_rest, lift_test, mark_timed,
    ablation, prior, mining, scaling,
)}
"""Every suite by its name, in the order ``list`` shows them."""


def describe() -> str:
    """One line per suite: its name and its docstring."""
    return "\n".join(f"{name:22s} {f.__doc__}" for name, f in SUITES.items())


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="the suites, one line each")
    r = sub.add_parser("run", help="run suites in the order given", epilog=describe(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("suites", nargs="+", metavar="SUITE", help="suite names (see the list below)")
    r.add_argument("--device", default="cuda:0")
    r.add_argument("--minutes", type=float, default=6.0, help="ablation: each mode trains for half of this [min]")
    r.add_argument("--modes", default="latent,delta,absolute", help="ablation: action modes, in order")
    r.add_argument("--prior", default=None, metavar="FILE", help="ablation: prior file of the latent mode")
    r.add_argument("--resume", action="store_true", help="ablation: continue each mode from its checkpoint")
    r.add_argument("--ppo", default="", metavar="FIELD=VALUE[,...]", help="ablation: PPOCfg overrides")
    r.add_argument("--prior-minutes", type=float, default=4.0, help="prior: training minutes in all")
    r.add_argument("--workers", type=int, default=None, help="lift-test: synthesis processes")
    r.add_argument("--lift-after", default=None, metavar="FILE", help="lift-test: wait for FILE before lifting")
    r.add_argument("--train-iterations", type=int, default=3, help="train-rnn: timed iterations per variant")
    r.add_argument("--limits", type=int, nargs="*", default=[], help="train-rnn: solver iteration limits to add")
    r.add_argument("--dry-run", action="store_true", help="print the commands instead of running them")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.command == "list":
        print(describe())
        return 0
    unknown = [s for s in args.suites if s not in SUITES]
    if unknown:
        print(f"unknown suite(s) {unknown}; the suites are: {', '.join(SUITES)}", file=sys.stderr)
        return 2
    call = Call(out=Path(os.environ.get("OUT", "/tmp/out")), device=args.device, minutes=args.minutes,
                modes=args.modes, prior=args.prior, resume=args.resume, ppo=args.ppo,
                prior_minutes=args.prior_minutes, workers=args.workers, lift_after=args.lift_after,
                train_iterations=args.train_iterations, limits=tuple(args.limits), dry_run=args.dry_run)
    call.out.mkdir(parents=True, exist_ok=True)
    if not call.dry_run and shutil.which("nvidia-smi"):
        card = subprocess.run(["nvidia-smi", "--query-gpu=name,memory.total,driver_version", "--format=csv,noheader"],
                              capture_output=True, text=True).stdout.strip()
        commit = os.environ.get("COMMIT") or (subprocess.run(["git", "rev-parse", "--short", "HEAD"],
                                                              capture_output=True, text=True).stdout.strip()
                                               if shutil.which("git") else "")
        print(card)
        (call.out / "device.txt").write_text(f"{card}\n{commit or 'unknown'}\n")
    start = time.perf_counter()
    for name in args.suites:
        print(f"## suite {name} at {time.perf_counter() - start:.0f}s", flush=True)
        SUITES[name](call)
    print(f"## done at {time.perf_counter() - start:.0f}s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
