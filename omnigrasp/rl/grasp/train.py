"""PPO training of the grasp policy (:func:`train_grasp`): the run, its resume, hard-negative mining between
chunks of iterations, and the latent-action checks."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
import yaml

from ..._paths import shipped_prior_path
from ..actions import JointActionCfg
from ..ppo import (
    PPOCfg,
    Runner,
    checkpoint_cfg,
    checkpoint_progress,
    compact_checkpoint,
    distributed_rank,
    latest_checkpoint,
    prepare_run_dir,
    prune_checkpoints,
    record_training_curve,
    to_yaml_dict,
)
from .env import GraspEnv, GraspEnvCfg, _load_objects, train_grasp_env_cfg
from .mining import HardNegativeMiner, MiningCfg, failures_from_summary, resume_miner


@dataclass(kw_only=True)
class TrainCfg:
    """One training run."""

    env: GraspEnvCfg = field(default_factory=train_grasp_env_cfg)
    """The task as trained (default: :func:`train_grasp_env_cfg`, the reach curriculum that first lifted objects)."""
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


def checkpoint_joint_actions(checkpoint: str | Path) -> JointActionCfg:
    """The joint-action mapping a checkpoint's policy was trained with (``GraspEnvCfg.action``), which the env that
    plays or evaluates it must use: its observation and its targets depend on it. Checkpoints written before delta
    actions acted absolutely."""
    env = checkpoint_cfg(checkpoint).get("env") or {}
    saved = env.get("action")
    return JointActionCfg(**saved) if saved else JointActionCfg(mode="absolute")


def check_prior_of_checkpoint(checkpoint: str | Path, decoder, cfg: dict | None = None) -> None:
    """Raise if ``decoder`` is not the motion prior the latent-action ``checkpoint`` was trained with: its latent
    outputs would decode into other motions. Checkpoints record the prior file's SHA-256 (``prior_fingerprint``);
    older ones, without it, are not checked."""
    cfg = checkpoint_cfg(checkpoint) if cfg is None else cfg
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


def _check_action_space(cfg: TrainCfg, env: GraspEnv) -> None:
    """A given env must act as ``cfg`` says: checkpoints record ``cfg.action``/``cfg.prior`` and load by them."""
    actual = "joint" if env.action_decoder is None else "latent"
    if actual != cfg.action:
        hint = "TrainCfg(action='joint')" if actual == "joint" else "TrainCfg(action='latent', prior=<its prior file>)"
        raise ValueError(f"the env passed to train_grasp acts in {actual} space but TrainCfg.action is {cfg.action!r}: "
                         f"pass {hint}, or build the env with action_decoder=omnigrasp.motion_prior.action_decoder_for("
                         "cfg.action, cfg.prior, device)")
    source = getattr(env.action_decoder, "source", None)
    if actual == "latent" and source is not None:
        expected = Path(cfg.prior) if cfg.prior else shipped_prior_path()
        if Path(source).resolve() != expected.resolve():
            raise ValueError(f"the env's decoder was read from {source} but TrainCfg.prior is {cfg.prior!r} "
                             f"(= {expected}): pass TrainCfg(prior={source!r}) so checkpoints load with this prior")


def train_grasp(cfg: TrainCfg, *, env: GraspEnv | None = None, action_decoder=None) -> tuple[Runner, Path]:
    """Train (or resume) a grasp policy; returns the runner and the run directory.

    The env is ``env``, or one built from ``cfg.env`` acting through ``action_decoder`` (latent actions: the motion
    prior's frozen decoder, ``omnigrasp.motion_prior.action_decoder_for(cfg.action, cfg.prior, device)``; None for
    joint actions).

    Writes the run folder's ``config.yaml``, ``curves.jsonl`` (one record per iteration, with samples and wall-clock
    over all resumes: :func:`omnigrasp.rl.ppo.curves.record_training_curve`), rsl-rl's logs and checkpoints (the latest
    ``TrainCfg.keep_checkpoints`` kept), and ``TrainCfg.compact_checkpoint`` after every chunk of iterations. A
    resume continues the iteration count, the curves' totals and the env's start-state schedule.

    Under torchrun (``WORLD_SIZE`` > 1) every rank runs its own env on its own device (``cuda:<LOCAL_RANK>``,
    seed + rank); rsl-rl averages the gradients, and rank 0 alone logs and writes checkpoints.
    """
    rank, world = distributed_rank()
    if world > 1 and cfg.run_dir is None:
        raise ValueError("distributed training needs an explicit run_dir shared by all ranks (--run-dir)")
    run_dir, resume = prepare_run_dir(cfg.run_dir, "grasp", cfg.resume)
    resume_cfg = checkpoint_cfg(resume) if resume is not None else None
    if rank == 0:
        (run_dir / "config.yaml").write_text(yaml.safe_dump(to_yaml_dict(cfg), sort_keys=False))
    torch.manual_seed(cfg.env.seed + rank)
    mined = checkpoint_progress(resume).get("mining") if resume is not None and cfg.mining.interval else None
    miner = None
    if env is None:
        if (cfg.action == "latent") != (action_decoder is not None):
            raise ValueError(f"TrainCfg.action is {cfg.action!r}: pass action_decoder=omnigrasp.motion_prior."
                             "action_decoder_for(cfg.action, cfg.prior, device) for latent actions, none for joint ones")
        objects = _load_objects(cfg.env)
        miner = resume_miner(len(objects), cfg.mining, mined)
        ids = miner.assign(cfg.env.num_envs) if miner is not None else None
        env = GraspEnv(cfg.env, objects=objects, object_ids=ids, action_decoder=action_decoder)
    elif mined is not None:
        miner = resume_miner(len(env.objects), cfg.mining, mined)
    _check_action_space(cfg, env)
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
        record_training_curve(runner, run_dir / "curves.jsonl", env_getter=lambda: runner.env)
    if miner is None and cfg.mining.interval > 0:
        miner = HardNegativeMiner(len(env.objects), cfg.mining)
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
                runner.progress["mining"] = miner.state_dict()  # saved with the next checkpoint; a resume goes on
                if cfg.stagger_episodes:
                    runner.env.stagger_episodes()
                with torch.inference_mode():  # the hidden states were made in the rollout's inference mode
                    every = torch.ones(runner.env.num_envs, dtype=torch.bool, device=runner.env.device)
                    runner.alg.actor.reset(every)
                    runner.alg.critic.reset(every)
                if log is not None:
                    log.write(json.dumps({"iteration": runner.current_learning_iteration, **record}) + "\n")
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
    # the pre-grasps and the start bank are per object: reused, not loaded and solved again (most of a rebuild)
    pregrasps, bank, synthesized = env.pregrasps, env.start_bank, env.synthesized_pregrasps
    del env
    new_env = GraspEnv(cfg, objects=objects, object_ids=ids, pregrasps=pregrasps, start_bank=bank,
                       action_decoder=env_decoder)
    new_env.synthesized_pregrasps = synthesized
    counts = np.bincount(ids, minlength=len(objects))
    record = {
        "rebuild_s": round(time.perf_counter() - t, 3),
        "failures_total": [round(float(x), 1) for x in miner.failures],
        "episodes_total": [round(float(x), 1) for x in miner.episodes],
        "worlds_per_object": [int(x) for x in counts],
    }
    print(f"[mining] worlds per object {record['worlds_per_object'][:12]}..., env rebuilt in {record['rebuild_s']} s")
    return new_env, record
