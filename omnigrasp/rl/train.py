"""PPO training of the grasp policy with rsl-rl's ``OnPolicyRunner``: run directories, atomic
checkpoints and resume."""

from __future__ import annotations

import dataclasses
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import yaml
from rsl_rl.runners import OnPolicyRunner

from ._normalization import clip_normalized_observations
from .actions import JointActionCfg
from .grasp_env import GraspEnv, GraspEnvCfg
from .mining import HardNegativeMiner, MiningCfg, failures_from_summary

RECURRENT_MODELS = {
    "indexed": "omnigrasp.rl._rnn:IndexedRNNModel",
    "masked": "RNNModel",
}
"""rsl-rl model class of each ``PPOCfg.recurrent_update``."""


@dataclass(kw_only=True)
class PPOCfg:
    """PPO and network settings. Paper: lr 5e-4, fixed σ 0.36, γ 0.99, clip 0.2, GRU 512 then a 3-layer MLP;
    the rest (horizon, minibatch, epochs, λ, critic coefficient, grad norm, MLP sizes) from the ref impl."""

    num_steps_per_env: int = 32
    """Rollout horizon per iteration (ref impl 32)."""
    learning_rate: float = 5.0e-4
    """Adam learning rate: throughout with "fixed", the start with "adaptive" (paper 5e-4; ref impl 2e-5)."""
    schedule: str = "adaptive"
    """"adaptive": rsl-rl's KL-adaptive rate, steered to ``desired_kl`` (docs/training.md); "fixed": the paper's."""
    desired_kl: float = 0.05
    """KL divergence per minibatch the adaptive rate steers to (summed over the action's dimensions)."""
    max_learning_rate: float | None = None
    """Upper bound of the adaptive rate (None: ``learning_rate``, its start; rsl-rl's own bound is 1e-2, under which a
    fresh policy's rate climbed to 3.8e-3 in its first update and the next one's KL reached 1,000: docs/training.md).
    Needs ``host_light_update``."""
    gamma: float = 0.99
    """Discount factor γ (paper 0.99)."""
    lam: float = 0.95
    """GAE λ (ref impl 0.95)."""
    clip_param: float = 0.2
    """Clip range of PPO's probability ratio (paper 0.2)."""
    num_learning_epochs: int = 6
    """Passes over the rollout per update (ref impl 6)."""
    minibatch_size: int = 16384
    """Samples per minibatch (ref impl); the number of minibatches is derived from it."""
    value_loss_coef: float = 5.0
    """Weight of the value loss (ref impl's critic coefficient 5)."""
    entropy_coef: float = 0.0
    """0: σ is fixed, so entropy is constant."""
    max_grad_norm: float = 50.0
    """Gradient norm clip (ref impl 50)."""
    bounds_loss_coef: float = 0.0
    """Weight of a penalty on action means beyond ±1.1 (ref impl 10; needs ``host_light_update``)."""
    value_normalization: bool = False
    """Train the critic on normalised value targets clamped to ±5 (ref impl's; needs ``host_light_update``)."""
    init_std: float = 0.36
    """Fixed action standard deviation."""
    learn_std: bool = False
    """Learn σ (False: fixed at ``init_std``, as the paper)."""
    rnn_type: str | None = None
    """Recurrent layer before the MLP ("gru", "lstm"; the paper's GRU 512), or None: a plain MLP (docs/training.md)."""
    rnn_hidden_dim: int = 512
    """Hidden units of the recurrent layer."""
    rnn_input_align: int = 8
    """Widen the RNN input with zeros to a multiple of this, for aligned GEMMs (1: not; with "indexed" only)."""
    mlp_hidden_dims: tuple[int, ...] = (512, 256, 128)
    """Actor MLP hidden layers."""
    critic_hidden_dims: tuple[int, ...] | None = (256, 256, 128)
    """Critic MLP hidden layers (None: the actor's)."""
    activation: str = "swish"
    """SiLU (= swish), as the ref impl."""
    obs_normalization: bool = True
    """Normalise the observations by their running mean and std (rsl-rl's normaliser)."""
    obs_clip: float | None = 5.0
    """Clamp the normalised observations to ±obs_clip, as the paper's code does (None: rsl-rl's, unbounded)."""
    save_interval: int = 50
    """Iterations between checkpoints (one is always written at the end)."""
    check_for_nan: bool = False
    """rsl-rl's per-step NaN check syncs the host; the scene already resets non-finite worlds."""
    logger: str = "tensorboard"
    """"tensorboard", or "jsonl" (scalars.jsonl in the run folder; needs no TensorBoard install)."""
    tf32_matmul: bool = True
    """On CUDA, run the networks' fp32 matmuls on TF32 tensor cores (process-wide; False: full fp32)."""
    host_light_update: bool = True
    """Run PPO's update as :class:`omnigrasp.rl._ppo.HostLightPPO` (rsl-rl's maths, less host work); False: rsl-rl's."""
    recurrent_update: str = "indexed"
    """How the update drops the RNN's padding: "indexed" (needs ``host_light_update``) or "masked" (rsl-rl's)."""

    def __post_init__(self):
        if self.schedule not in ("fixed", "adaptive"):
            raise ValueError(f'PPOCfg.schedule must be "fixed" or "adaptive", got {self.schedule!r}')
        if self.bounds_loss_coef < 0.0 or (self.bounds_loss_coef and not self.host_light_update):
            raise ValueError(f"PPOCfg.bounds_loss_coef must be >= 0 and needs host_light_update=True (HostLightPPO "
                             f"computes it), got {self.bounds_loss_coef!r} with host_light_update={self.host_light_update}")
        if self.value_normalization and not self.host_light_update:
            raise ValueError("PPOCfg.value_normalization needs host_light_update=True (HostLightPPO computes the "
                             "normalised value loss)")
        if self.recurrent_update not in RECURRENT_MODELS:
            raise ValueError(f"PPOCfg.recurrent_update must be one of {sorted(RECURRENT_MODELS)}, got "
                             f"{self.recurrent_update!r}")
        if not (isinstance(self.rnn_input_align, int) and self.rnn_input_align >= 1):
            raise ValueError(f"PPOCfg.rnn_input_align must be a positive integer, got {self.rnn_input_align!r}")
        if not self.learning_rate > 0.0:
            raise ValueError(f"PPOCfg.learning_rate must be > 0, got {self.learning_rate!r}")
        if not self.desired_kl > 0.0:
            raise ValueError(f"PPOCfg.desired_kl must be > 0, got {self.desired_kl!r}")

    @classmethod
    def from_checkpoint(cls, ppo: dict):
        """The settings stored in a checkpoint's ``infos["omnigrasp"]["ppo"]`` (YAML lists back to tuples); a field
        it predates takes its default, one retired since is dropped."""
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in ppo.items() if k in known})

    def runner_dict(self, num_envs: int) -> dict:
        """The nested dict rsl-rl 5.5 takes (the typed config stays on our side)."""
        batch = num_envs * self.num_steps_per_env

        def model(hidden: tuple[int, ...]) -> dict:
            m = {
                "class_name": "MLPModel" if self.rnn_type is None
                else RECURRENT_MODELS[self.recurrent_update],
                "hidden_dims": list(hidden),
                "activation": self.activation,
                "obs_normalization": self.obs_normalization,
            }
            if self.rnn_type is not None:
                m.update(rnn_type=self.rnn_type, rnn_hidden_dim=self.rnn_hidden_dim, rnn_num_layers=1)
                if self.recurrent_update == "indexed":
                    m["input_align"] = self.rnn_input_align
            return m

        return {
            "num_steps_per_env": self.num_steps_per_env,
            "save_interval": self.save_interval,
            "check_for_nan": self.check_for_nan,
            "tf32_matmul": self.tf32_matmul,
            "obs_clip": self.obs_clip if self.obs_normalization else None,
            "obs_groups": {"actor": ["policy"], "critic": ["critic"]},
            "logger": "tensorboard" if self.logger == "tensorboard" else {"class_name": "omnigrasp.rl._log_writer:JsonlLogWriter"},
            "algorithm": {
                "class_name": "omnigrasp.rl._ppo:HostLightPPO" if self.host_light_update else "PPO",
                "learning_rate": self.learning_rate,
                "schedule": self.schedule,
                "desired_kl": self.desired_kl,
                "gamma": self.gamma,
                "lam": self.lam,
                "clip_param": self.clip_param,
                "num_learning_epochs": self.num_learning_epochs,
                "num_mini_batches": max(1, batch // self.minibatch_size),
                "value_loss_coef": self.value_loss_coef,
                "entropy_coef": self.entropy_coef,
                "max_grad_norm": self.max_grad_norm,
                "use_clipped_value_loss": True,
                **({"bounds_loss_coef": self.bounds_loss_coef} if self.bounds_loss_coef else {}),
                **({"value_normalization": True} if self.value_normalization else {}),
                **({"max_learning_rate": self.max_learning_rate or self.learning_rate} if self.host_light_update else {}),
            },
            "actor": {
                **model(self.mlp_hidden_dims),
                "distribution_cfg": {
                    "class_name": "GaussianDistribution",
                    "init_std": self.init_std,
                    "learn_std": self.learn_std,
                },
            },
            "critic": model(self.critic_hidden_dims or self.mlp_hidden_dims),
        }


@dataclass(kw_only=True)
class TrainCfg:
    """One training run."""

    env: GraspEnvCfg = field(default_factory=GraspEnvCfg)
    ppo: PPOCfg = field(default_factory=PPOCfg)
    max_iterations: int = 1000
    """PPO iterations of this run (a resumed run runs this many more)."""
    run_dir: str | None = None
    """Folder of the run (config, TensorBoard logs, checkpoints); None: runs/grasp/<date_time>."""
    resume: str | None = None
    """A checkpoint to continue from, or "auto": the latest checkpoint in ``run_dir``."""
    mining: MiningCfg = field(default_factory=MiningCfg)
    """Hard-negative mining: reassign objects to worlds every ``mining.interval`` iterations."""
    action: str = "joint"
    """"joint": the PD targets as ``GraspEnvCfg.action`` maps them; "latent": the motion prior's 48-d space."""
    prior: str | None = None
    """Motion prior file for ``action="latent"`` (None: the shipped one)."""
    stagger_episodes: bool = True
    """Delay each world's first episode (and after each mining rebuild) by a random part of the table's time."""
    max_minutes: float | None = None
    """Stop after this much training wall-clock [min], checked every ``chunk_iterations`` (None: no limit)."""
    chunk_iterations: int = 10
    """Iterations between wall-clock checks, ``compact_checkpoint`` writes and old-checkpoint pruning."""
    compact_checkpoint: str | None = None
    """Also keep the whole training state here, compact, after every chunk (:func:`compact_checkpoint`)."""
    keep_checkpoints: int = 3
    """Full checkpoints (model_<it>.pt) kept in the run folder; older ones are deleted (0: keep all)."""


def action_decoder_for(action: str, prior: str | None, device):
    """The frozen latent-action decoder for ``action="latent"`` (None for joint actions)."""
    if action == "joint":
        return None
    if action != "latent":
        raise ValueError(f"action must be 'joint' or 'latent', got {action!r}")
    from ..motion_prior import latent_action_decoder

    return latent_action_decoder(prior, device=device)


def checkpoint_action_decoder(checkpoint: str | Path, device):
    """The action decoder a grasp checkpoint was trained with (None for joint actions); raises if the prior file
    it names is no longer the one it was trained with."""
    cfg = _checkpoint_cfg(checkpoint)
    decoder = action_decoder_for(cfg.get("action", "joint"), cfg.get("prior"), device)
    check_prior_of_checkpoint(checkpoint, decoder, cfg)
    return decoder


def checkpoint_joint_actions(checkpoint: str | Path) -> JointActionCfg:
    """The joint-action mapping a checkpoint's policy was trained with (``GraspEnvCfg.action``), which the env that
    plays or evaluates it must use: its observation and its targets depend on it. Checkpoints written before delta
    actions acted absolutely."""
    env = _checkpoint_cfg(checkpoint).get("env") or {}
    saved = env.get("action")
    return JointActionCfg(**saved) if saved else JointActionCfg(mode="absolute")


def _checkpoint_cfg(checkpoint: str | Path) -> dict:
    """The run configuration a checkpoint carries under ``infos["omnigrasp"]`` ({} if none). Memory-mapped: the
    networks' tensors are not read, so asking a checkpoint for its config costs no full load."""
    data = torch.load(Path(checkpoint), map_location="cpu", weights_only=False, mmap=True)
    return (data.get("infos") or {}).get("omnigrasp") or {}


def check_prior_of_checkpoint(checkpoint: str | Path, decoder, cfg: dict | None = None) -> None:
    """Raise if ``decoder`` is not the motion prior the latent-action ``checkpoint`` was trained with: its latent
    outputs would decode into other motions. Checkpoints record the prior file's SHA-256 (``prior_fingerprint``);
    older ones, without it, are not checked."""
    cfg = _checkpoint_cfg(checkpoint) if cfg is None else cfg
    expected = cfg.get("prior_fingerprint")
    actual = getattr(decoder, "fingerprint", None)
    if decoder is None or expected is None or actual is None or expected == actual:
        return
    named = cfg.get("prior") or "the shipped prior (assets/priors/pulsex_small.pt)"
    raise ValueError(
        f"{checkpoint} was trained through the motion prior {named} with SHA-256 {expected[:12]}…, but "
        f"{decoder.source} is now {actual[:12]}…: pass the prior file it was trained with (--prior FILE; the "
        "priors shipped earlier are in the git history of assets/priors/pulsex_small.pt)"
    )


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


def grasp_training_runner(
    env: GraspEnv, ppo: PPOCfg, *, log_dir: str | Path | None = None, stagger_episodes: bool = True
) -> Runner:
    """The runner that trains a grasp policy on ``env``, as ``train_grasp`` builds it: the worlds' episodes
    staggered first (``GraspEnv.stagger_episodes``, ``TrainCfg.stagger_episodes``), then rsl-rl's runner on
    ``ppo``'s settings. Benchmarks that time or study training build theirs here, so they train what users do."""
    if stagger_episodes:
        env.stagger_episodes()
    return Runner(env, ppo.runner_dict(env.num_envs), log_dir=None if log_dir is None else str(log_dir),
                  device=str(env.device))


def load_runner(checkpoint: str | Path, env: GraspEnv) -> Runner:
    """A runner for ``env`` with the checkpoint's networks (rebuilt from the checkpoint's own config) loaded."""
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    cfg = _checkpoint_cfg(path)
    if not cfg:
        raise ValueError(f"{path} holds no omnigrasp config (infos['omnigrasp']); was it written by omnigrasp train?")
    ppo = PPOCfg.from_checkpoint(cfg["ppo"])
    runner = Runner(env, ppo.runner_dict(env.num_envs), log_dir=None, device=str(env.device))
    data = torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    # a policy file (policy_checkpoint) holds the actor alone
    what = None if "critic_state_dict" in data else {"actor": True, "iteration": True}
    runner.load(str(path), load_cfg=what, map_location=str(env.device))
    return runner


def load_policy(checkpoint: str | Path, env: GraspEnv):
    """The deterministic policy of a checkpoint, for ``env``.

    Returns the actor model: call ``policy(obs)`` for actions and ``policy.reset(dones)`` after each step.
    """
    return load_runner(checkpoint, env).get_inference_policy(device=str(env.device))


def export_policy(
    checkpoint: str | Path, env: GraspEnv, *, onnx: str | Path | None = None, torchscript: str | Path | None = None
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


def compact_checkpoint(source: str | Path, target: str | Path) -> Path:
    """Write ``source``'s whole training state to ``target`` with the optimizer's moments in bf16 (the networks,
    normalisers, counters and infos unchanged): about half the size, and it resumes as the original does (torch's
    optimizer casts its state back to the parameters' fp32 on load). The optimizer is rsl-rl's
    ``optimizer_state_dict`` or, in a PULSE-X distillation checkpoint, ``optimizer``. Written atomically; returns
    ``target``."""
    data = torch.load(Path(source), map_location="cpu", weights_only=False)
    for optimizer in ("optimizer_state_dict", "optimizer"):
        opt = data.get(optimizer)
        if opt is None:
            continue
        for state in opt["state"].values():
            for key, value in state.items():
                if torch.is_tensor(value) and value.is_floating_point() and value.numel() > 1:
                    state[key] = value.to(torch.bfloat16)
    return _save_atomic(data, target)


def policy_checkpoint(source: str | Path, target: str | Path) -> Path:
    """Write what playing and evaluating need of ``source`` to ``target``: the actor (with its observation
    normaliser), the iteration and the infos, without the critic and the optimizer. ``eval``, ``play``, the demo and
    :func:`load_policy` read it; it cannot be resumed. Written atomically; returns ``target``."""
    data = torch.load(Path(source), map_location="cpu", weights_only=False)
    keep = {k: data[k] for k in ("actor_state_dict", "iter", "infos") if k in data}
    return _save_atomic(keep, target)


def _save_atomic(data: dict, target: str | Path) -> Path:
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(target.name + ".tmp")
    torch.save(data, tmp)
    os.replace(tmp, target)
    return target


def prune_checkpoints(run_dir: str | Path, keep: int) -> list[Path]:
    """Delete all but the ``keep`` latest ``model_<it>.pt`` of ``run_dir`` (``keep`` 0: none); returns the deleted."""
    if keep <= 0:
        return []
    found = sorted(
        (int(m.group(1)), p) for p in Path(run_dir).glob("model_*.pt") if (m := re.fullmatch(r"model_(\d+)\.pt", p.name))
    )
    gone = [p for _, p in found[:-keep]]
    for p in gone:
        p.unlink(missing_ok=True)
    return gone


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The model_<iteration>.pt with the highest iteration in ``run_dir`` (None if there is none)."""
    best, best_it = None, -1
    for p in Path(run_dir).glob("model_*.pt"):
        m = re.fullmatch(r"model_(\d+)\.pt", p.name)
        if m and int(m.group(1)) > best_it:
            best, best_it = p, int(m.group(1))
    return best


def to_yaml_dict(obj) -> dict:
    """A dataclass config as plain YAML-able data: tuples become lists, functions (a reward or termination term's
    ``func``) their ``module:qualname``."""

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if callable(x):
            return f"{getattr(x, '__module__', '?')}:{getattr(x, '__qualname__', repr(x))}"
        return x

    return clean(dataclasses.asdict(obj))


def prepare_run_dir(run_dir: str | None, task: str, resume: str | None) -> tuple[Path, Path | None]:
    """Create a run folder (None: ``runs/<task>/<date_time>``) and find the checkpoint to resume from.

    Args:
        run_dir: the folder, or None for a new dated one.
        task: subfolder of ``runs/`` for new folders ("grasp", "imitate", "distill").
        resume: None (start afresh), "auto" (the latest ``model_<it>.pt`` in the folder, if any) or a path.

    Returns:
        (the folder, the checkpoint or None).
    """
    folder = Path(run_dir or Path("runs") / task / time.strftime("%Y-%m-%d_%H-%M-%S"))
    folder.mkdir(parents=True, exist_ok=True)
    checkpoint = None
    if resume == "auto":
        checkpoint = latest_checkpoint(folder)
    elif resume:
        checkpoint = Path(resume)
        if not checkpoint.is_file():
            raise FileNotFoundError(f"checkpoint {checkpoint} does not exist; pass a model_<it>.pt or --resume auto")
    return folder, checkpoint


def distributed_rank() -> tuple[int, int]:
    """(rank, world size) of this process under torchrun (0, 1 without it)."""
    return int(os.getenv("RANK", "0")), int(os.getenv("WORLD_SIZE", "1"))


def _check_action_space(cfg: TrainCfg, env: GraspEnv) -> None:
    """A given env must act as ``cfg`` says: checkpoints record ``cfg.action``/``cfg.prior`` and load by them."""
    actual = "joint" if env.action_decoder is None else "latent"
    if actual != cfg.action:
        hint = "TrainCfg(action='joint')" if actual == "joint" else "TrainCfg(action='latent', prior=<its prior file>)"
        raise ValueError(f"the env passed to train_grasp acts in {actual} space but TrainCfg.action is {cfg.action!r}: "
                         f"pass {hint}, or build the env with action_decoder=action_decoder_for(cfg.action, cfg.prior, device)")
    source = getattr(env.action_decoder, "source", None)
    if actual == "latent" and source is not None:
        from ..motion_prior import default_prior_path

        expected = Path(cfg.prior) if cfg.prior else default_prior_path()
        if Path(source).resolve() != expected.resolve():
            raise ValueError(f"the env's decoder was read from {source} but TrainCfg.prior is {cfg.prior!r} "
                             f"(= {expected}): pass TrainCfg(prior={source!r}) so checkpoints load with this prior")


def train_grasp(cfg: TrainCfg, *, env: GraspEnv | None = None) -> tuple[Runner, Path]:
    """Train (or resume) a grasp policy; returns the runner and the run directory.

    Writes the run folder's ``config.yaml``, ``curves.jsonl`` (one record per iteration, with samples and wall-clock
    over all resumes: :func:`omnigrasp.rl.curves.record_training_curve`), rsl-rl's logs and checkpoints (the latest
    ``TrainCfg.keep_checkpoints`` kept), and ``TrainCfg.compact_checkpoint`` after every chunk of iterations. A
    resume continues the iteration count, the curves' totals and the env's start-state schedule.

    Under torchrun (``WORLD_SIZE`` > 1) every rank runs its own env on its own device (``cuda:<LOCAL_RANK>``,
    seed + rank); rsl-rl averages the gradients, and rank 0 alone logs and writes checkpoints.
    """
    rank, world = distributed_rank()
    if world > 1 and cfg.run_dir is None:
        raise ValueError("distributed training needs an explicit run_dir shared by all ranks (--run-dir)")
    run_dir, resume = prepare_run_dir(cfg.run_dir, "grasp", cfg.resume)
    resume_cfg = _checkpoint_cfg(resume) if resume is not None else None
    if rank == 0:
        (run_dir / "config.yaml").write_text(yaml.safe_dump(to_yaml_dict(cfg), sort_keys=False))
    torch.manual_seed(cfg.env.seed + rank)
    if env is not None:
        _check_action_space(cfg, env)
    env = env or GraspEnv(cfg.env, action_decoder=action_decoder_for(cfg.action, cfg.prior, cfg.env.device))
    runner = grasp_training_runner(env, cfg.ppo, log_dir=run_dir, stagger_episodes=cfg.stagger_episodes)
    runner.omnigrasp_cfg = to_yaml_dict(cfg)
    if env.action_decoder is not None:
        runner.omnigrasp_cfg["prior_fingerprint"] = env.action_decoder.fingerprint
    if resume is not None:
        check_prior_of_checkpoint(resume, env.action_decoder, resume_cfg)
        infos = runner.load(str(resume)) or {}
        runner.progress = dict(infos.get("progress") or {})
        env.schedule_steps = int(runner.progress.get("env_steps", 0))
        runner.current_learning_iteration += 1  # the checkpoint's iteration is done
        print(f"resumed from {resume} at iteration {runner.current_learning_iteration} "
              f"({runner.progress.get('samples', 0):,} samples so far); --max-iterations counts from here")
    if rank == 0:
        from .curves import record_training_curve

        record_training_curve(runner, run_dir / "curves.jsonl", env_getter=lambda: runner.env)
    miner = HardNegativeMiner(len(env.objects), cfg.mining) if cfg.mining.interval > 0 else None
    start = time.perf_counter()
    done, since_mining = 0, 0
    log = (run_dir / "mining.jsonl").open("a") if miner is not None and rank == 0 else None
    try:
        while done < cfg.max_iterations:
            chunk = min(cfg.chunk_iterations, cfg.max_iterations - done)
            if miner is not None:
                chunk = min(chunk, cfg.mining.interval - since_mining)
            runner.learn(chunk)
            runner.current_learning_iteration += 1  # learn() leaves it at its last, finished iteration
            done += chunk
            since_mining += chunk
            if rank == 0:
                _after_chunk(runner, run_dir, cfg)
            out_of_time = cfg.max_minutes is not None and time.perf_counter() - start >= 60.0 * cfg.max_minutes
            if done >= cfg.max_iterations or out_of_time:
                break
            if miner is not None and since_mining >= cfg.mining.interval:
                since_mining = 0
                runner.env, record = remine(runner.env, miner, cfg.mining.failure_metric)
                if cfg.stagger_episodes:
                    runner.env.stagger_episodes()
                with torch.inference_mode():  # the hidden states were made in the rollout's inference mode
                    every = torch.ones(runner.env.num_envs, dtype=torch.bool, device=runner.env.device)
                    runner.alg.actor.reset(every)
                    runner.alg.critic.reset(every)
                if log is not None:
                    log.write(yaml.safe_dump({"iteration": runner.current_learning_iteration, **record},
                                             default_flow_style=True))
                    log.flush()
    finally:
        if log is not None:
            log.close()
        runner.close_logs()
    runner.current_learning_iteration -= 1  # the last finished iteration, as rsl-rl's learn() leaves it
    return runner, run_dir


def _after_chunk(runner: Runner, run_dir: Path, cfg: TrainCfg) -> None:
    """Between chunks of iterations: the compact training state, and only the latest full checkpoints kept."""
    latest = latest_checkpoint(run_dir)
    if cfg.compact_checkpoint is not None and latest is not None:
        compact_checkpoint(latest, cfg.compact_checkpoint)
    prune_checkpoints(run_dir, cfg.keep_checkpoints)


def remine(env: GraspEnv, miner: HardNegativeMiner, metric: str = "succ_grasp") -> tuple[GraspEnv, dict]:
    """Count the env's failures per object, draw a new world → object assignment and rebuild the env with it
    (per-world meshes are fixed when Newton builds its model). Returns the new env and a log record."""
    failures, episodes = failures_from_summary(env.per_object.summary().per_object, metric)
    miner.add(failures, episodes)
    ids = miner.assign(env.num_envs)
    t = time.perf_counter()
    cfg, objects, env_decoder = env.cfg, env.objects, env.action_decoder
    del env
    new_env = GraspEnv(cfg, objects=objects, object_ids=ids, action_decoder=env_decoder)
    counts = np.bincount(ids, minlength=len(objects))
    record = {
        "rebuild_s": round(time.perf_counter() - t, 3),
        "failures_total": [int(x) for x in miner.failures],
        "worlds_per_object": [int(x) for x in counts],
    }
    print(f"[mining] worlds per object {record['worlds_per_object'][:12]}..., env rebuilt in {record['rebuild_s']} s")
    return new_env, record
