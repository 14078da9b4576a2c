"""rsl-rl's ``OnPolicyRunner`` with atomic, self-describing checkpoints; loading and exporting a policy."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import torch
from rsl_rl.env import VecEnv
from rsl_rl.runners import OnPolicyRunner

from .checkpoints import checkpoint_cfg, is_training_state
from .config import PPOCfg
from .normalization import clip_normalized_observations


class Runner(OnPolicyRunner):
    """rsl-rl's runner with atomic, self-describing checkpoints: written to a temporary file, then renamed,
    with the run's configuration under ``infos["omnigrasp"]`` and its progress under ``infos["progress"]``
    (samples, wall-clock and env steps over all resumes) so a checkpoint loads and resumes on its own."""

    omnigrasp_cfg: dict | None = None
    progress: dict | None = None
    """Totals over the run and all its resumes: ``samples``, ``wall_s``, ``env_steps`` (per world); kept up to date by
    :func:`record_training_curve` and restored on resume."""

    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        if str(device).startswith("cuda"):  # TF32 or full fp32 matmuls, as the config asks (PPOCfg.tf32_matmul)
            torch.set_float32_matmul_precision("high" if train_cfg.get("tf32_matmul", PPOCfg.tf32_matmul) else "highest")
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self._keep_one_log_writer()
        if train_cfg.get("obs_clip") is not None:  # PPOCfg.obs_clip
            clip_normalized_observations(self.alg, train_cfg["obs_clip"])
            self.alg.compile(None)  # rsl-rl's model wrappers again, now around the clipped normaliser (no compilation)

    def _keep_one_log_writer(self) -> None:
        """One log writer for the runner's life: rsl-rl's ``learn()`` opens a writer when it starts and stops it when
        it ends, which would open a new TensorBoard event file (and store the code state again) at every chunk of
        iterations that ``train_grasp`` runs. The writer is opened on the first call and flushed after each;
        :meth:`close_logs` stops it."""
        logger = self.logger
        opened = logger.init_logging_writer
        self._stop_writer = logger.stop_logging_writer

        def init_once() -> None:
            if getattr(logger, "writer", None) is None:
                opened()

        def flush() -> None:
            writer = getattr(logger, "writer", None)
            flush_writer = getattr(writer, "flush", None)
            if flush_writer is not None:
                flush_writer()

        logger.init_logging_writer = init_once
        logger.stop_logging_writer = flush

    def close_logs(self) -> None:
        """Stop the log writer (its files closed); a later ``learn()`` opens a new one."""
        if getattr(self.logger, "writer", None) is not None:
            self._stop_writer()
            close = getattr(self.logger.writer, "close", None)
            if close is not None:
                close()
            self.logger.writer = None

    def _configure_multi_gpu(self) -> None:
        """rsl-rl's torchrun setup (NCCL, one GPU per rank), plus CPU ranks over gloo for tests and laptops."""
        world = int(os.getenv("WORLD_SIZE", "1"))
        if world > 1 and not str(self.device).startswith("cuda"):
            self.gpu_world_size = world
            self.is_distributed = True
            self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
            self.gpu_global_rank = int(os.getenv("RANK", "0"))
            self.cfg["multi_gpu"] = {
                "global_rank": self.gpu_global_rank,
                "local_rank": self.gpu_local_rank,
                "world_size": world,
            }
            if not torch.distributed.is_initialized():
                torch.distributed.init_process_group(backend="gloo", rank=self.gpu_global_rank, world_size=world)
            return
        super()._configure_multi_gpu()

    def save(self, path: str, infos: dict | None = None) -> None:
        infos = {**(infos or {}), "omnigrasp": self.omnigrasp_cfg, "progress": dict(self.progress or {})}
        tmp = f"{path}.tmp"
        super().save(tmp, infos)
        os.replace(tmp, path)


def load_runner(checkpoint: str | Path, env: VecEnv) -> Runner:
    """A runner for ``env`` with the checkpoint's networks (rebuilt from the checkpoint's own config) loaded."""
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    cfg = checkpoint_cfg(path)
    if not cfg:
        raise ValueError(f"{path} holds no omnigrasp config (infos['omnigrasp']); was it written by omnigrasp train?")
    ppo = PPOCfg.from_checkpoint(cfg["ppo"])
    with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model architectures, noise when playing
        runner = Runner(env, ppo.runner_dict(env.num_envs), log_dir=None, device=str(env.device))
    data = torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    # a policy file (policy_checkpoint) holds the actor alone
    what = None if is_training_state(data) else {"actor": True, "iteration": True}
    runner.load(str(path), load_cfg=what, map_location=str(env.device))
    return runner


def load_policy(checkpoint: str | Path, env: VecEnv):
    """The deterministic policy of a checkpoint, for ``env``.

    Returns the actor model: call ``policy(obs)`` for actions and ``policy.reset(dones)`` after each step.
    """
    return load_runner(checkpoint, env).get_inference_policy(device=str(env.device))


def export_policy(
    checkpoint: str | Path, env: VecEnv, *, onnx: str | Path | None = None, torchscript: str | Path | None = None
) -> list[Path]:
    """Write the checkpoint's deterministic policy as ONNX and/or TorchScript (CPU, batch size 1).

    Inputs: the ``policy`` observation group (``ObsLayout.policy`` values) and, for the recurrent policy,
    the GRU hidden state; outputs: the actions (and the next hidden state).
    """
    runner = load_runner(checkpoint, env)
    written = []
    for path, export in ((onnx, runner.export_policy_to_onnx), (torchscript, runner.export_policy_to_jit)):
        if path is None:
            continue
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        export(str(path.parent), filename=path.name)
        written.append(path)
    return written
