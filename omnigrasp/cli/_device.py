"""The one device resolver of every command: ``--device auto|cpu|cuda|cuda:N`` to a device that exists here."""

from __future__ import annotations

from ._parser import CliError

CPU_WORLD_STEPS_PER_S = 190.0
"""World × policy steps per second of the physics on a 2-core CPU [1/s] (docs/simulation.md)."""
CPU_MANY_WORLDS = 64
"""More worlds than this on the CPU get a note on how slow that is, and the quick alternative."""


def resolve_device(name: str) -> tuple[str, str]:
    """The device to run on for a ``--device`` value, and a one-line note that says which it took and why.

    "auto" takes ``cuda:0`` when torch and Warp both see a CUDA GPU, else the CPU; "cuda" means ``cuda:0``. In a
    rank of torchrun (``LOCAL_RANK`` set) every CUDA device means the rank's own GPU, ``cuda:<LOCAL_RANK>``.
    Raises :class:`CliError` (naming the value and the fix) for a CUDA device this machine does not have.
    """
    import os

    import torch

    if name == "cpu":
        return "cpu", "cpu"
    torch_count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    warp_count = _warp_cuda_device_count() if torch_count else 0
    rank, asked = os.environ.get("LOCAL_RANK"), name
    if name == "auto":
        if not (torch_count and warp_count):
            why = "torch sees a CUDA GPU but Warp cannot load the CUDA driver" if torch_count else "no CUDA GPU here"
            return "cpu", f"cpu (--device auto: {why})"
        name = "cuda"
    index = int(rank) if rank is not None else 0 if name == "cuda" else int(name.split(":", 1)[1])
    if torch_count == 0:
        build = "a CPU-only build of torch" if torch.version.cuda is None else "no NVIDIA driver or GPU visible"
        raise CliError(f"--device {name}: this machine has no CUDA GPU ({build}); use --device cpu, or auto "
                       "(CUDA when present, else the CPU)")
    if index >= torch_count:
        have = ", ".join(f"cuda:{i}" for i in range(torch_count))
        raise CliError(f"--device {name}: this machine has {torch_count} CUDA GPU(s) ({have}); use one of them, "
                       "or --device auto")
    if index >= warp_count:
        raise CliError(f"--device {name}: torch sees the GPU but Warp does not (Warp sees {warp_count} CUDA "
                       "device(s); check the NVIDIA driver); use --device cpu")
    why = f" (rank {rank} of torchrun)" if rank is not None else " (--device auto)" if asked == "auto" else ""
    return f"cuda:{index}", f"cuda:{index}, {torch.cuda.get_device_name(index)}{why}"


def _warp_cuda_device_count() -> int:
    import warp as wp

    from ..warp_setup import quiet_warp

    quiet_warp()
    return int(wp.get_cuda_device_count())


def cpu_load_note(worlds: int, world_steps: int | None, quick: str) -> str | None:
    """A one-line note for ``worlds`` parallel worlds on the CPU (None for few): the physics alone of
    ``world_steps`` world × policy steps takes about ``world_steps / CPU_WORLD_STEPS_PER_S`` seconds (None: say
    it per policy step), and ``quick`` names the options of a quick run."""
    if worlds <= CPU_MANY_WORLDS:
        return None
    if world_steps is None:
        cost = f"about {worlds / CPU_WORLD_STEPS_PER_S:.2g} s per policy step"
    else:
        cost = f"about {_duration(world_steps / CPU_WORLD_STEPS_PER_S)}"
    return (f"note: {worlds} worlds on the CPU are slow (the physics alone: {cost} on 2 cores); for a quick CPU run: "
            f"{quick}")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h" if seconds < 2 * 86400 else f"{seconds / 86400:.0f} days"
