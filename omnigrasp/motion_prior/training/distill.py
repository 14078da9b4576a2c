"""PULSE-X by online distillation (DAgger) of a PHC-X teacher.

Each iteration rolls out the student (encoder → z ~ q → decoder) in the imitation env for
``num_steps_per_env`` steps, labels every visited state with the teacher's deterministic action, then
minimises over minibatches of whole world rollouts

    L = mean ‖(D(s_p, z) − a_teacher) / σ_a‖  +  β · mean KL(q(z | s_p, s_g) ‖ p(z | s_p))  +  c · mean ‖μ_q,t − μ_q,t−1‖² / 48

with z = μ_q + σ_q·ε drawn by reparameterisation and σ_a the running std (+ 0.01) of the teacher's action per
hinge (``normalize_action_error``; the records' ``action_mse`` is the plain, unscaled error). The first term is
the norm of the error vector, as in the PULSE reference code (``action_loss``; "mse" takes the mean of squares
instead). β follows a KL warm-up, linearly from ``kl_coef_min`` (0.001) to ``kl_coef_max`` (0.01) over
``kl_anneal_iterations`` and constant after. These are the PULSE family's ``kld_coefficient_min`` / ``_max``,
but its reference code anneals the other way, from 0.01 down to 0.001. The last term (c = 0.005, the PULSE
family's AR(1) coefficient) keeps consecutive latent means of one episode close. Adam at lr 5e-4 (paper).

The run directory holds ``config.yaml``, ``curves.jsonl`` (one record per iteration, its samples and training
wall-clock summed over all resumes), TensorBoard logs, the latest ``model_<it>.pt`` checkpoints (full model +
optimiser + those totals, atomic) and ``prior.pt``, the self-contained decoder + prior file
(:mod:`omnigrasp.motion_prior._decoder`). A run goes on in time-limited pieces on any machine: ``max_wall_s`` ends a
piece, ``compact_checkpoint`` keeps its whole state in one file (fp32 networks, bf16 Adam moments; within
:data:`~omnigrasp.motion_prior._state.STATE_FILE_LIMIT`) and ``resume`` continues from it. The DAgger memory is not
part of the state: a resumed piece refills it from its own rollouts.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml

from ...rl.imitation import ImitationEnv, ImitationEnvCfg
from ...rl.ppo import compact_checkpoint, prepare_run_dir, prune_checkpoints, to_yaml_dict
from .. import (
    ACTION_LOSSES,
    PulseX,
    PulseXCfg,
    action_fit,
    check_compact_state,
    compact_state_bytes,
    gaussian_kl,
    mlp_parameter_count,
    module_state_bytes,
)
from .imitation import load_imitation_policy

_CKPT_FORMAT = "omnigrasp.pulsex_distill"


@dataclass(kw_only=True)
class DistillCfg:
    """One PULSE-X distillation run."""

    teacher: str = ""
    """The PHC-X checkpoint (a model_<it>.pt of ``omnigrasp train imitate``)."""
    env: ImitationEnvCfg = field(default_factory=ImitationEnvCfg)
    pulse: PulseXCfg = field(default_factory=PulseXCfg)
    num_steps_per_env: int = 32
    """Rollout horizon per iteration."""
    learning_rate: float = 5.0e-4
    """Adam learning rate (paper)."""
    num_learning_epochs: int = 5
    """Passes over the training data per iteration."""
    aggregate_iterations: int = 1
    """DAgger's dataset aggregation: each update trains on the rollouts of the last this-many iterations
    (1: the newest only). Short runs with few worlds gain most from a long memory."""
    aggregate_max_samples: int = 1 << 20
    """...and on at most this many samples (whole iterations, at least the newest; docs/motion_prior.md)."""
    minibatch_size: int = 16384
    """Samples per minibatch (whole world rollouts are kept together)."""
    kl_coef_min: float = 1.0e-3
    """β at iteration 0."""
    kl_coef_max: float = 1.0e-2
    """β after the warm-up."""
    kl_anneal_iterations: int = 1000
    """Iterations of the linear warm-up of β (the other way from PULSE's schedule: docs/motion_prior.md)."""
    smooth_coef: float = 5.0e-3
    """Weight c of the latent smoothness term."""
    max_grad_norm: float = 5.0
    """Gradient norm clip (docs/motion_prior.md)."""
    action_loss: str = "norm"
    """Reduction of a sample's action error over the hinges: "norm" (PULSE's code) or "mse" (:func:`action_fit`)."""
    normalize_action_error: bool = True
    """Measure the action error in units of the teacher's per-hinge action spread (running std + ε)."""
    rollout_sample: bool = True
    """Roll out z drawn from q (False: its mean)."""
    max_iterations: int = 1000
    """Iterations of this call (a resumed run continues its count)."""
    max_wall_s: float | None = None
    """Stop after the first iteration that ends past this wall-clock time of the call [s] (None: no limit)."""
    save_interval: int = 50
    """Iterations between checkpoints (one is always written at the end)."""
    compact_checkpoint: str | None = None
    """Also keep the whole training state here with every checkpoint, compact (fp32 networks, bf16 Adam moments),
    replaced in place: what the next piece resumes from, on another machine. The networks must fit
    :data:`~omnigrasp.motion_prior._state.STATE_FILE_LIMIT` (checked before training)."""
    keep_checkpoints: int = 3
    """Full checkpoints (model_<it>.pt) kept in the run folder; older ones are deleted (0: keep all)."""
    run_dir: str | None = None
    """Folder of the run; None: runs/distill/<date_time>."""
    resume: str | None = None
    """A checkpoint to continue from, or "auto": the latest in ``run_dir``."""
    seed: int = 0
    """Seed of torch (weights, latent draws); a resumed piece adds the iteration it starts at."""

    def __post_init__(self):
        if self.action_loss not in ACTION_LOSSES:
            raise ValueError(f"DistillCfg.action_loss = {self.action_loss!r}; use one of {ACTION_LOSSES}")

    def beta(self, iteration: int) -> float:
        """The KL weight of an iteration."""
        if self.kl_anneal_iterations <= 0:
            return self.kl_coef_max
        f = min(1.0, iteration / self.kl_anneal_iterations)
        return self.kl_coef_min + f * (self.kl_coef_max - self.kl_coef_min)


BOUNDED_PULSE_X = {"encoder_hidden_dims": (384, 256), "prior_hidden_dims": (256, 256), "decoder_hidden_dims": (512, 512)}
"""PULSE-X networks of the resumable pieces: 1.96 M parameters, a 15.0 MiB compact training state within one 16 MiB
state file (the paper's [3096, 2048, 1024] three times: 36.9 M, 282 MiB; docs/motion_prior.md, "Bounded state"). The
decoder is the shipped prior's [512, 512]; the encoder, which reads the 2026 imitation observations, is the one cut."""


def bounded_pulsex_cfg(**overrides) -> PulseXCfg:
    """PULSE-X with the networks of the resumable pieces (:data:`BOUNDED_PULSE_X`); ``overrides`` replace any field."""
    return PulseXCfg(**{**BOUNDED_PULSE_X, **overrides})


def distillation_state_bytes(pulse: PulseXCfg) -> int:
    """The size [bytes] of a distillation's compact training state with ``pulse``'s networks (encoder, prior and
    decoder with their normalisers), computed without building them."""
    from ...kernels.imitation import GOAL_VALUES_PER_BODY
    from ...rl import ObsLayout
    from ...sim import Scene, load_humanoid_spec

    proprio, goal = ObsLayout().proprio, GOAL_VALUES_PER_BODY * Scene.HUMANOID_BODIES
    actions, lat = load_humanoid_spec().dof_count, pulse.latent_dim
    params = (mlp_parameter_count(proprio + goal, pulse.encoder_hidden_dims, 2 * lat)
              + mlp_parameter_count(proprio, pulse.prior_hidden_dims, 2 * lat)
              + mlp_parameter_count(proprio + lat, pulse.decoder_hidden_dims, actions))
    norms = 2 * (proprio + goal + actions) + 3  # mean and var of the three normalisers, and their counts
    return compact_state_bytes(params, norms)


def check_distillation_state(pulse: PulseXCfg, target: str, nbytes: int | None = None) -> None:
    """Raise if the compact training state of ``pulse``'s networks (``nbytes``, default
    :func:`distillation_state_bytes`) would not fit one state file (``target``)."""
    b = BOUNDED_PULSE_X
    check_compact_state(
        distillation_state_bytes(pulse) if nbytes is None else nbytes,
        what=f"PULSE-X encoder {list(pulse.encoder_hidden_dims)}, prior {list(pulse.prior_hidden_dims)}, decoder "
             f"{list(pulse.decoder_hidden_dims)}",
        target=target,
        fix=f"pass smaller networks, --encoder-hidden {','.join(map(str, b['encoder_hidden_dims']))} --prior-hidden "
            f"{','.join(map(str, b['prior_hidden_dims']))} --decoder-hidden {','.join(map(str, b['decoder_hidden_dims']))}"
            " (15.0 MiB; bounded_pulsex_cfg())",
    )


_NETWORK_FIELDS = ("latent_dim", "encoder_hidden_dims", "prior_hidden_dims", "decoder_hidden_dims", "activation")


def saved_pulsex_cfg(checkpoint_data: dict) -> PulseXCfg:
    """The :class:`PulseXCfg` a distillation checkpoint's networks were built with."""
    saved = checkpoint_data["model_config"]["pulse"]
    return PulseXCfg(**{k: tuple(v) if isinstance(v, list) else v for k, v in saved.items()})


def check_resumed_pulsex(checkpoint: str | Path, checkpoint_data: dict, pulse: PulseXCfg) -> None:
    """Raise if the distillation ``checkpoint`` (its loaded ``checkpoint_data``) holds other networks than ``pulse``
    builds: its weights would not load."""
    saved = saved_pulsex_cfg(checkpoint_data)
    def value(cfg: PulseXCfg, name: str):
        v = getattr(cfg, name)
        return tuple(v) if isinstance(v, (list, tuple)) else v

    differ = [k for k in _NETWORK_FIELDS if value(saved, k) != value(pulse, k)]
    if differ:
        have = ", ".join(f"{k} {getattr(saved, k)}" for k in differ)
        want = ", ".join(f"{k} {getattr(pulse, k)}" for k in differ)
        raise ValueError(f"{checkpoint} holds PULSE-X networks with {have}, this run builds {want}: pass the "
                         "checkpoint's sizes (or leave the size options out to take them)")


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclass
class DistillResult:
    """What :func:`train_distillation` produced."""

    model: PulseX
    run_dir: Path
    prior_path: Path
    """The exported decoder + prior file."""
    records: list[dict]
    """One record per iteration of this call (also in ``curves.jsonl``)."""


def _save_atomic(obj: dict, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def load_pulsex(checkpoint: str | Path, device: str = "cpu") -> PulseX:
    """The PULSE-X model (encoder, prior, decoder, normalisers) of a distillation checkpoint."""
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    data = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(data, dict) or data.get("format") != _CKPT_FORMAT:
        raise ValueError(f"{path} is not a PULSE-X distillation checkpoint (written by `omnigrasp train distill`)")
    mc = data["model_config"]
    pulse = PulseXCfg(**{k: tuple(v) if isinstance(v, list) else v for k, v in mc["pulse"].items()})
    model = PulseX(mc["proprio_dim"], mc["goal_dim"], mc["action_dim"], pulse)
    model.load_state_dict(data["model"])
    return model.to(device).eval()


def pulsex_policy(model: PulseX):
    """The deterministic encoder → decoder imitation policy of a PULSE-X model (for evaluation)."""

    def policy(obs):
        with torch.no_grad():
            return model.act(obs["policy"])

    return policy


def dagger_memory_iterations(cfg: DistillCfg, num_envs: int) -> int:
    """How many iterations of rollouts the DAgger memory keeps: ``cfg.aggregate_iterations``, fewer where
    they would hold more than ``cfg.aggregate_max_samples`` samples, never fewer than one."""
    per_iteration = cfg.num_steps_per_env * num_envs
    return max(1, min(cfg.aggregate_iterations, cfg.aggregate_max_samples // per_iteration))


def train_distillation(
    cfg: DistillCfg,
    *,
    env: ImitationEnv | None = None,
    teacher=None,
    on_record: Callable[[dict], None] | None = None,
) -> DistillResult:
    """Distil a PHC-X checkpoint into PULSE-X (module doc); returns the model, the run folder and the prior file.

    Args:
        env: the imitation env to roll out in (default: built from ``cfg.env``).
        teacher: a policy obs → actions (default: loaded from ``cfg.teacher``).
        on_record: called with each iteration's record (as written to ``curves.jsonl``).
    """
    run_dir, resume = prepare_run_dir(cfg.run_dir, "distill", cfg.resume)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(to_yaml_dict(cfg), sort_keys=False))
    saved = torch.load(resume, map_location="cpu", weights_only=True) if resume is not None else None
    if saved is not None and saved.get("format") != _CKPT_FORMAT:
        raise ValueError(f"{resume} is not a PULSE-X distillation checkpoint; pass a model_<it>.pt or state file "
                         "written by `omnigrasp train distill`")
    if saved is not None:
        check_resumed_pulsex(resume, saved, cfg.pulse)
    start = int(saved["iter"]) + 1 if saved is not None else 0
    torch.manual_seed(cfg.seed + start)
    env = env or ImitationEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + start))
    if teacher is None:
        if not cfg.teacher:
            raise ValueError("distillation needs a teacher: DistillCfg.teacher = a PHC-X model_<it>.pt (--teacher)")
        teacher = load_imitation_policy(cfg.teacher, env)
    teacher_sha = file_sha256(cfg.teacher) if cfg.teacher and Path(cfg.teacher).is_file() else None
    dev = env.device
    model = PulseX(env.layout.proprio, env.goal_dim, env.num_actions, cfg.pulse).to(dev)
    if cfg.compact_checkpoint is not None:
        check_distillation_state(cfg.pulse, cfg.compact_checkpoint, module_state_bytes([model]))
    opt = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate)
    progress = {"samples": 0, "wall_s": 0.0}
    if saved is not None:
        model.load_state_dict(saved["model"])
        opt.load_state_dict(saved["optimizer"])  # bf16 moments of a compact state come back as fp32
        progress.update(saved.get("progress") or {})
        before = saved.get("teacher_sha256")
        if before is not None and teacher_sha is not None and before != teacher_sha:
            print(f"[distill] note: the teacher {cfg.teacher} changed since {resume} was written (SHA-256 "
                  f"{before[:12]}… → {teacher_sha[:12]}…); distillation goes on with the new one")
        print(f"resumed from {resume} at iteration {start} ({progress['samples']:,} samples so far)")
        del saved
    else:
        norm = getattr(teacher, "obs_normalizer", None)
        if hasattr(norm, "mean") and hasattr(norm, "std") and hasattr(norm, "count"):
            p = env.layout.proprio
            model.proprio_norm.set(norm.mean[:p], norm.std[:p], float(norm.count))
            model.goal_norm.set(norm.mean[p:], norm.std[p:], float(norm.count))

    writer = _tensorboard(run_dir)
    records: list[dict] = []
    t_start = time.perf_counter()
    horizon, n = cfg.num_steps_per_env, env.num_envs
    worlds_per_mb = max(1, min(n, cfg.minibatch_size // horizon))
    memory: collections.deque = collections.deque(maxlen=dagger_memory_iterations(cfg, n))
    log_file = (run_dir / "curves.jsonl").open("a")
    it = start - 1
    for it in range(start, start + cfg.max_iterations):
        t_it = time.perf_counter()
        obs_buf = torch.empty(horizon, n, env.num_obs, device=dev)
        label_buf = torch.empty(horizon, n, env.num_actions, device=dev)
        cont = torch.empty(horizon, n, dtype=torch.bool, device=dev)
        rew_sum = torch.zeros((), device=dev)
        err_sum = torch.zeros((), device=dev)
        ep = torch.zeros(2, device=dev)  # finished episodes, successes
        model.eval()
        with torch.no_grad():
            for t in range(horizon):
                obs = env.get_observations()
                x = obs["policy"]
                model.update_normalization(x)
                obs_buf[t] = x
                label_buf[t] = teacher(obs)
                model.action_norm.update(label_buf[t])
                _, rew, done, _ = env.step(model.act(x, sample=cfg.rollout_sample))
                cont[t] = ~done
                rew_sum += rew.mean()
                err_sum += env.last_errors["e_mpjpe"].mean()
                ep += torch.stack([done.float().sum(), torch.nan_to_num(env.last_episode["success"], nan=0.0).sum()])
        memory.append((obs_buf, label_buf, cont))
        model.train()
        beta = cfg.beta(it)
        sums = torch.zeros(5, device=dev)
        grad_peak = torch.zeros((), device=dev)
        batches = 0
        for _ in range(cfg.num_learning_epochs):
            for b in torch.randperm(len(memory)).tolist():
                obs_b, label_b, cont_b = memory[b]
                perm = torch.randperm(n, device=dev)
                for s in range(0, n, worlds_per_mb):
                    idx = perm[s : s + worlds_per_mb]
                    step = _update(model, opt, cfg, beta, obs_b[:, idx], label_b[:, idx], cont_b[:, idx])
                    sums += step
                    grad_peak = torch.maximum(grad_peak, step[4])
                    batches += 1
        sums = (sums / max(batches, 1)).tolist()

        episodes = float(ep[0])
        rec = {
            "iteration": it,
            "beta": beta,
            "loss": sums[0],
            "action_mse": sums[1],
            "kl": sums[2],
            "smooth": sums[3],
            "grad_norm": sums[4],
            "grad_norm_max": float(grad_peak),
            "reward": float(rew_sum) / horizon,
            "e_mpjpe_mm": float(err_sum) / horizon,
            "episodes": episodes,
            "success_rate": float(ep[1]) / episodes if episodes > 0 else None,
            "iteration_s": time.perf_counter() - t_it,
        }
        progress["samples"] += horizon * n
        progress["wall_s"] += rec["iteration_s"]
        rec["samples"], rec["wall_s"] = int(progress["samples"]), round(float(progress["wall_s"]), 2)
        records.append(rec)
        log_file.write(json.dumps(rec) + "\n")
        log_file.flush()
        if writer is not None:
            for k in (
                "loss", "action_mse", "kl", "smooth", "grad_norm", "grad_norm_max", "beta", "reward", "e_mpjpe_mm"
            ):
                writer.add_scalar(f"Distill/{k}", rec[k], it)
        print(
            f"[distill] it {it}: loss {rec['loss']:.4f} (mse {rec['action_mse']:.4f}, kl {rec['kl']:.3f}, β {beta:.4f}), "
            f"reward {rec['reward']:.3f}, E_mpjpe {rec['e_mpjpe_mm']:.1f} mm, {rec['iteration_s']:.1f} s"
        )
        if on_record is not None:
            on_record(rec)
        if cfg.save_interval > 0 and it % cfg.save_interval == 0:
            _keep_state(model, opt, it, cfg, run_dir, progress, teacher_sha)
        if cfg.max_wall_s is not None and time.perf_counter() - t_start >= cfg.max_wall_s:
            break
    log_file.close()
    if writer is not None:
        writer.close()
    _keep_state(model, opt, max(it, 0), cfg, run_dir, progress, teacher_sha)
    record = {
        "teacher": str(cfg.teacher) if cfg.teacher else "given in code",
        "motions": cfg.env.motions,
        "iterations": it + 1,
        "samples_this_call": len(records) * horizon * n,
        "wall_s_this_call": time.perf_counter() - t_start,
        "final": records[-1] if records else None,
    }
    prior_path = run_dir / "prior.pt"
    _save_atomic(model.export(training=record), prior_path)
    return DistillResult(model=model, run_dir=run_dir, prior_path=prior_path, records=records)


def _update(model: PulseX, opt, cfg: DistillCfg, beta: float, obs, labels, cont) -> torch.Tensor:
    """One gradient step on rollouts [T, m, ·] of m worlds.

    Returns (loss, mse, kl, smooth, gradient norm before clipping): the norm is logged so that a loss
    spike can be told apart as one large step (norm far above its usual value) or drifting labels.
    """
    horizon, m = obs.shape[:2]
    s_n, mu_q, ls_q, mu_p, ls_p = model.distributions(obs.reshape(horizon * m, -1))
    z = mu_q + torch.exp(ls_q) * torch.randn_like(mu_q)
    err = model.decode(s_n, z) - labels.reshape(horizon * m, -1)
    mse = err.square().mean()
    scaled = err / (model.action_norm.std + model.action_norm.eps) if cfg.normalize_action_error else err
    fit = action_fit(scaled, cfg.action_loss)
    kl = gaussian_kl(mu_q, ls_q, mu_p, ls_p).mean()
    mu_seq = mu_q.reshape(horizon, m, -1)
    pairs = cont[:-1].float()
    step_diff = (mu_seq[1:] - mu_seq[:-1]).square().mean(dim=-1)
    smooth = (step_diff * pairs).sum() / pairs.sum().clamp_min(1.0)
    loss = fit + beta * kl + cfg.smooth_coef * smooth
    opt.zero_grad()
    loss.backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.max_grad_norm)
    opt.step()
    return torch.stack([loss.detach(), mse.detach(), kl.detach(), smooth.detach(), grad_norm.detach()])


def _checkpoint(model: PulseX, opt: torch.optim.Optimizer, it: int, cfg: DistillCfg, progress: dict,
                teacher_sha: str | None) -> dict:
    return {
        "format": _CKPT_FORMAT,
        "version": 1,
        "iter": it,
        "model": model.state_dict(),
        "optimizer": opt.state_dict(),
        "model_config": model.config_dict(),
        "cfg": to_yaml_dict(cfg),
        "progress": dict(progress),
        "teacher_sha256": teacher_sha,
    }


def _keep_state(model: PulseX, opt, it: int, cfg: DistillCfg, run_dir: Path, progress: dict, teacher_sha) -> None:
    """Write ``model_<it>.pt``, the compact state (``cfg.compact_checkpoint``) and prune the older checkpoints."""
    path = run_dir / f"model_{it}.pt"
    _save_atomic(_checkpoint(model, opt, it, cfg, progress, teacher_sha), path)
    if cfg.compact_checkpoint is not None:
        compact_checkpoint(path, cfg.compact_checkpoint)
    prune_checkpoints(run_dir, cfg.keep_checkpoints)


def _tensorboard(run_dir: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(log_dir=str(run_dir))
