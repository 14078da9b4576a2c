"""PHC-X: PPO training of the motion imitator with rsl-rl, run directories, atomic checkpoints and resume in
time-limited pieces (a compact state file that the next piece, on any machine, continues)."""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml
from tensordict import TensorDict

from ...rl.grasp import HardNegativeMiner, MiningCfg, resume_miner
from ...rl.imitation import ImitationEnv, ImitationEnvCfg
from ...rl.ppo import (
    Curve,
    PPOCfg,
    Runner,
    compact_checkpoint,
    is_training_state,
    latest_checkpoint,
    policy_checkpoint,
    prepare_run_dir,
    prune_checkpoints,
    record_training_curve,
    to_yaml_dict,
)
from .. import check_compact_state, compact_state_bytes, mlp_parameter_count, module_state_bytes

PHC_X_HIDDEN_DIMS = (2048, 1536, 1024, 1024, 512, 512)
"""The paper's PHC-X MLP (actor and critic): 21.5 M parameters, a 164 MiB compact training state."""
BOUNDED_ACTOR_DIMS = (512, 512, 256)
"""PHC-X actor MLP of the resumable pieces: with :data:`BOUNDED_CRITIC_DIMS`, 2.02 M parameters and a 15.5 MiB
compact training state, within one 16 MiB state file (docs/motion_prior.md, "Bounded state")."""
BOUNDED_CRITIC_DIMS = (256, 128)
"""PHC-X critic MLP of the resumable pieces (see :data:`BOUNDED_ACTOR_DIMS`)."""

IMITATION_CURVE_KEYS = (
    "/reward/total", "/reward/pos", "/reward/rot", "/reward/vel", "/reward/ang_vel",
    "/imitation/e_g_mpjpe_mm", "/imitation/e_mpjpe_mm", "/imitation/max_body_error_m", "/imitation/terminated_rate",
    "/imitation/episodes", "/imitation/success_rate", "/imitation/episode_e_g_mpjpe_mm",
    "/imitation/episode_e_mpjpe_mm",
)  # fmt: skip
"""Episode extras of :class:`ImitationEnv` each row of a PHC-X run's ``curves.jsonl`` carries (iteration means)."""


@dataclass(kw_only=True)
class ImitationPPOCfg(PPOCfg):
    """PPO and network settings of PHC-X: the grasp policy's PPO with the paper's imitator values — an MLP
    [2048, 1536, 1024, 1024, 512, 512] (no recurrent layer), fixed σ 0.05, a constant lr 2e-5 (the grasp policy's
    KL-adaptive default is not measured for the imitator) — and PHC's critic: normalised value targets and an
    unclipped value loss (docs/motion_prior.md)."""

    learning_rate: float = 2.0e-5
    schedule: str = "fixed"
    init_std: float = 0.05
    value_normalization: bool = True
    clip_value_loss: bool = False
    rnn_type: str | None = None
    mlp_hidden_dims: tuple[int, ...] = PHC_X_HIDDEN_DIMS
    critic_hidden_dims: tuple[int, ...] | None = None


@dataclass(kw_only=True)
class ClipMiningCfg:
    """Hard-negative mining of clips, PHC's "auto PMCP" sampling: the clips the imitator fails more often start
    more episodes. Every ``interval`` iterations the failure counts of the episodes that ended (a failure: the
    episode drifted off its reference, not its clip's or time's end) are added to the faded earlier ones, and a
    ``share`` of the starts is drawn in proportion to each clip's failure rate, the rest by duration."""

    interval: int = 0
    """PPO iterations between re-weightings (0: no mining, every start drawn by duration)."""
    share: float = 0.5
    """Share of the starts drawn from the failure rates, in [0, 1] (PHC: 1, its sampling is the failures alone; 0:
    the rates are logged but the starts stay by duration)."""
    weighting: str = "rate"
    """``"rate"``: failures over episodes per clip; ``"count"``: failures (PHC's termination history)."""
    memory: float = 0.5
    """Share of the earlier counts kept at each re-weighting, in (0, 1]."""

    def __post_init__(self):
        if self.interval < 0:
            raise ValueError(f"ClipMiningCfg.interval must be >= 0 (0: off), got {self.interval}")
        if not 0.0 <= self.share <= 1.0:
            raise ValueError(f"ClipMiningCfg.share must be in [0, 1], got {self.share}")
        MiningCfg(weighting=self.weighting, memory=self.memory)  # the same checks

    def miner_cfg(self) -> MiningCfg:
        return MiningCfg(interval=self.interval, weighting=self.weighting, memory=self.memory)


@dataclass(kw_only=True)
class ImitationTrainCfg:
    """One PHC-X training run."""

    env: ImitationEnvCfg = field(default_factory=ImitationEnvCfg)
    ppo: ImitationPPOCfg = field(default_factory=ImitationPPOCfg)
    max_iterations: int = 1000
    """PPO iterations of this call (a resumed run continues its count)."""
    run_dir: str | None = None
    """Folder of the run (config, TensorBoard logs, checkpoints); None: runs/imitate/<date_time>."""
    resume: str | None = None
    """A checkpoint to continue from, or "auto": the latest checkpoint in ``run_dir``."""
    bc_iterations: int = 0
    """Behaviour-cloning warm start before PPO (0: off, the paper): iterations of rolling out the actor and
    regressing it onto :meth:`ImitationEnv.reference_actions` (PD targets at the reference's next hinge
    angles). Short CPU runs use it; it is skipped when resuming."""
    bc_learning_rate: float = 1.0e-3
    """Adam learning rate of the warm start."""
    bc_epochs: int = 4
    """Full-batch gradient steps per warm-start iteration."""
    max_minutes: float | None = None
    """Stop after this much wall-clock of the call [min] (checked every ``chunk_iterations``; the warm start
    counts), with a checkpoint written; None: run all ``max_iterations``."""
    chunk_iterations: int = 10
    """Iterations between wall-clock checks, ``compact_checkpoint`` writes and old-checkpoint pruning."""
    compact_checkpoint: str | None = None
    """Also keep the whole training state here after every chunk, compact (fp32 networks, bf16 Adam moments),
    replaced in place: what the next piece resumes from, on another machine. The network must fit
    :data:`~omnigrasp.motion_prior._state.STATE_FILE_LIMIT` (checked before training)."""
    keep_checkpoints: int = 3
    """Full checkpoints (model_<it>.pt) kept in the run folder; older ones are deleted (0: keep all)."""
    clip_mining: ClipMiningCfg = field(default_factory=ClipMiningCfg)
    """Hard-negative mining of clips (off by default); its counts travel in the checkpoint, a resume goes on."""


def bounded_imitation_ppo_cfg(**overrides) -> ImitationPPOCfg:
    """PHC-X's PPO settings with the network of the resumable pieces (:data:`BOUNDED_ACTOR_DIMS`,
    :data:`BOUNDED_CRITIC_DIMS`); ``overrides`` replace any field."""
    return ImitationPPOCfg(**{"mlp_hidden_dims": BOUNDED_ACTOR_DIMS, "critic_hidden_dims": BOUNDED_CRITIC_DIMS,
                              **overrides})


def _rollout_obs(policy: torch.Tensor) -> TensorDict:
    return TensorDict({"policy": policy, "critic": policy}, batch_size=[policy.shape[0]], device=policy.device)


def behaviour_cloning_warmstart(
    runner: Runner, env: ImitationEnv, cfg: ImitationTrainCfg, *, on_iteration: Callable[[int, float], None] | None = None
) -> list[float]:
    """Regress the actor's mean onto the reference actions along its own rollouts (DAgger-style); returns
    the loss of each iteration (also passed to ``on_iteration(iteration, loss)``). Updates the actor's
    observation normaliser with the visited states."""
    actor = runner.alg.actor
    opt = torch.optim.Adam(actor.parameters(), lr=cfg.bc_learning_rate)
    horizon = cfg.ppo.num_steps_per_env
    losses = []
    for it in range(cfg.bc_iterations):
        obs_buf, target_buf = [], []
        actor.train()
        with torch.no_grad():
            for _ in range(horizon):
                obs = env.get_observations()
                actor.update_normalization(obs)
                obs_buf.append(obs["policy"].clone())
                target_buf.append(env.reference_actions().clone())
                env.step(actor(obs))
        x = torch.cat(obs_buf)
        y = torch.cat(target_buf)
        batch = _rollout_obs(x)
        for _ in range(cfg.bc_epochs):
            loss = (actor(batch) - y).square().mean()
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(actor.parameters(), cfg.ppo.max_grad_norm)
            opt.step()
        losses.append(loss.item())
        print(f"[bc warm start] iteration {it}: action MSE {losses[-1]:.4f}")
        if on_iteration is not None:
            on_iteration(it, losses[-1])
    return losses


def train_imitation(cfg: ImitationTrainCfg, *, env: ImitationEnv | None = None) -> tuple[Runner, Path]:
    """Train (or resume) a PHC-X imitator; returns the runner and the run directory.

    The run directory holds ``config.yaml``, ``curves.jsonl`` (one record per PPO iteration with the samples and
    training wall-clock over all resumes, :func:`~omnigrasp.rl.ppo.curves.record_training_curve`; warm-start
    iterations as ``"phase": "bc"`` records), rsl-rl's logs and the latest ``model_<it>.pt`` checkpoints, whose
    ``infos["omnigrasp"]`` carries the run's config (``"task": "imitate"``) so that a checkpoint loads on its own
    (:func:`load_imitation_policy`) and ``infos["progress"]`` the totals a resume continues. With
    ``cfg.compact_checkpoint`` the whole state is also kept there after every chunk of iterations.

    A resume takes the network from nothing but ``cfg`` and refuses a checkpoint of another shape; it draws its
    clip starts and actions from the seed plus the iteration it starts at, so a piece does not replay the draws of
    the one before.
    """
    run_dir, resume = prepare_run_dir(cfg.run_dir, "imitate", cfg.resume)
    start = 0
    if resume is not None:
        check_resumed_network(resume, cfg.ppo)
        start = int(torch.load(resume, map_location="cpu", weights_only=False, mmap=True)["iter"]) + 1
    (run_dir / "config.yaml").write_text(yaml.safe_dump(to_yaml_dict(cfg), sort_keys=False))
    torch.manual_seed(cfg.env.seed + start)
    env = env or ImitationEnv(dataclasses.replace(cfg.env, seed=cfg.env.seed + start))
    runner = Runner(env, cfg.ppo.runner_dict(env.num_envs), log_dir=str(run_dir), device=str(env.device))
    runner.omnigrasp_cfg = {"task": "imitate", **to_yaml_dict(cfg)}
    if cfg.compact_checkpoint is not None:
        check_imitation_state(cfg.ppo, cfg.compact_checkpoint, module_state_bytes([runner.alg.actor, runner.alg.critic]))
    if resume is not None:
        infos = runner.load(str(resume)) or {}
        runner.progress = dict(infos.get("progress") or {})
        runner.current_learning_iteration += 1  # the checkpoint's iteration is done
        print(f"resumed from {resume} at iteration {runner.current_learning_iteration} "
              f"({runner.progress.get('samples', 0):,} samples so far); --max-iterations counts from here")
    curves = run_dir / "curves.jsonl"
    record_training_curve(runner, curves, env_getter=lambda: runner.env, keys=IMITATION_CURVE_KEYS)
    mining = cfg.clip_mining
    miner = None
    if mining.interval > 0:
        mined = runner.progress.get("mining") if resume is not None else None
        miner = resume_miner(env.motion_lib.clip_count, mining.miner_cfg(), mined, drawn="clips")
        if miner is None:
            miner = HardNegativeMiner(env.motion_lib.clip_count, mining.miner_cfg())
        else:
            env.set_clip_probabilities(mined_clip_probabilities(env, miner, mining.share))
    t_start = time.perf_counter()
    if resume is None and cfg.bc_iterations > 0:
        _warm_start_with_curve(runner, env, cfg, Curve(curves, phase="bc"))
    env.take_clip_counts()  # mining counts the PPO episodes
    done, since_mining = 0, 0
    log = (run_dir / "mining.jsonl").open("a") if miner is not None else None
    try:
        while done < cfg.max_iterations:
            chunk = min(cfg.chunk_iterations, cfg.max_iterations - done)
            if miner is not None:
                chunk = min(chunk, mining.interval - since_mining)
            runner.learn(chunk)
            runner.current_learning_iteration += 1  # learn() leaves it at its last, finished iteration
            done += chunk
            since_mining += chunk
            if miner is not None and since_mining >= mining.interval:
                since_mining = 0
                record = remine_clips(env, miner, mining.share)
                runner.progress["mining"] = miner.state_dict()  # saved with the next checkpoint; a resume goes on
                log.write(json.dumps({"iteration": runner.current_learning_iteration - 1, **record}) + "\n")
                log.flush()
            latest = latest_checkpoint(run_dir)
            if cfg.compact_checkpoint is not None and latest is not None:
                compact_checkpoint(latest, cfg.compact_checkpoint)
            prune_checkpoints(run_dir, cfg.keep_checkpoints)
            if cfg.max_minutes is not None and time.perf_counter() - t_start >= 60.0 * cfg.max_minutes:
                break
    finally:
        if log is not None:
            log.close()
        runner.close_logs()
    runner.current_learning_iteration -= 1  # the last finished iteration, as rsl-rl's learn() leaves it
    return runner, run_dir


def mined_clip_probabilities(env: ImitationEnv, miner: HardNegativeMiner, share: float) -> torch.Tensor:
    """P(clip) [C]: ``share`` of it from the miner's failure scores, the rest by duration."""
    mined = torch.as_tensor(miner.probabilities(), dtype=torch.float32, device=env.device)
    return share * mined + (1.0 - share) * env.duration_probabilities()


def remine_clips(env: ImitationEnv, miner: HardNegativeMiner, share: float) -> dict:
    """Add the env's clip counts since the last call to ``miner`` and re-weight the env's starts; returns the
    record of ``mining.jsonl``: episodes and failure rate over the interval, the rate per motion kind (the clips'
    ``kind``: a procedural kind, "amass", or "other" where a clip has none), and the clips drawn most."""
    failures, episodes = (x.cpu().numpy() for x in env.take_clip_counts())
    miner.add(failures, episodes)
    p = mined_clip_probabilities(env, miner, share)
    env.set_clip_probabilities(p)
    names = env.motion_lib.names
    kinds: dict[str, list[float]] = {}
    for kind, f, e in zip(env.motion_lib.kinds, failures, episodes, strict=True):
        acc = kinds.setdefault(kind or "other", [0.0, 0.0])
        acc[0] += float(f)
        acc[1] += float(e)
    top = torch.argsort(p, descending=True)[:8].tolist()
    base = env.duration_probabilities()
    return {
        "episodes": int(episodes.sum()),
        "failure_rate": round(float(failures.sum() / max(episodes.sum(), 1.0)), 4),
        "failure_rate_by_kind": {k: round(f / e, 3) for k, (f, e) in sorted(kinds.items()) if e > 0},
        "most_drawn": [{"clip": names[i], "share": round(float(p[i]), 5), "by_duration": round(float(base[i]), 5)}
                       for i in top],
    }


def imitation_state_bytes(ppo: ImitationPPOCfg) -> int:
    """The size [bytes] of a PHC-X run's compact training state with ``ppo``'s networks (actor and critic on the
    2026 imitation observations, each with its observation normaliser, the actor's fixed σ and the critic's value
    normaliser), computed without building them."""
    from ...kernels.imitation import GOAL_VALUES_PER_BODY
    from ...rl import ObsLayout
    from ...sim import Scene, load_humanoid_spec

    obs = ObsLayout().proprio + GOAL_VALUES_PER_BODY * Scene.HUMANOID_BODIES
    actions = load_humanoid_spec().dof_count
    critic = ppo.critic_hidden_dims or ppo.mlp_hidden_dims
    params = mlp_parameter_count(obs, ppo.mlp_hidden_dims, actions) + mlp_parameter_count(obs, critic, 1)
    fixed = 2 * (3 * obs + 1) + actions  # each observation normaliser's mean, var, std, count; the fixed action σ
    if ppo.value_normalization:
        fixed += 3 + 1  # the value normaliser's mean, var, std, count
    return compact_state_bytes(params, fixed)


def check_imitation_state(ppo: ImitationPPOCfg, target: str, nbytes: int | None = None) -> None:
    """Raise if the compact training state of ``ppo``'s networks (``nbytes``, default :func:`imitation_state_bytes`)
    would not fit one state file (``target``, :data:`~omnigrasp.motion_prior._state.STATE_FILE_LIMIT`)."""
    critic = ppo.critic_hidden_dims or ppo.mlp_hidden_dims
    check_compact_state(
        imitation_state_bytes(ppo) if nbytes is None else nbytes,
        what=f"PHC-X actor {list(ppo.mlp_hidden_dims)}, critic {list(critic)}",
        target=target,
        fix=f"pass a smaller network, --hidden {','.join(map(str, BOUNDED_ACTOR_DIMS))} --critic-hidden "
            f"{','.join(map(str, BOUNDED_CRITIC_DIMS))} (15.5 MiB; bounded_imitation_ppo_cfg())",
    )


def _warm_start_with_curve(runner: Runner, env: ImitationEnv, cfg: ImitationTrainCfg, curve: Curve) -> None:
    """The behaviour-cloning warm start, its iterations counted in ``runner.progress`` and recorded in ``curve``."""
    progress = runner.progress
    per_iteration = cfg.ppo.num_steps_per_env * env.num_envs
    last = time.perf_counter()

    def on_iteration(it: int, loss: float) -> None:
        nonlocal last
        now = time.perf_counter()
        progress["samples"] += per_iteration
        progress["wall_s"] += now - last
        last = now
        curve.add({"iteration": it, "samples": int(progress["samples"]), "wall_s": round(progress["wall_s"], 2),
                   "bc_action_mse": loss})

    behaviour_cloning_warmstart(runner, env, cfg, on_iteration=on_iteration)


def check_resumed_network(checkpoint: str | Path, ppo: ImitationPPOCfg) -> None:
    """Raise if a run with ``ppo``'s networks cannot continue the PHC-X ``checkpoint``: it holds a policy alone
    (``--export-policy``: no critic, no optimizer) or other networks (their weights would not load)."""
    if not is_training_state(torch.load(checkpoint, map_location="cpu", weights_only=False, mmap=True)):
        raise ValueError(f"{checkpoint} holds a PHC-X policy alone (--export-policy), not a training state: resume "
                         "from the state it was exported from (a model_<it>.pt or --compact-checkpoint file)")
    _, saved = read_imitation_checkpoint(checkpoint)
    want = (tuple(ppo.mlp_hidden_dims), tuple(ppo.critic_hidden_dims or ppo.mlp_hidden_dims))
    have = (tuple(saved.mlp_hidden_dims), tuple(saved.critic_hidden_dims or saved.mlp_hidden_dims))
    if want != have:
        raise ValueError(
            f"{checkpoint} holds a PHC-X actor {list(have[0])} and critic {list(have[1])}, this run builds actor "
            f"{list(want[0])} and critic {list(want[1])}: pass --hidden {','.join(map(str, have[0]))} --critic-hidden "
            f"{','.join(map(str, have[1]))} (or leave both out to take the checkpoint's)"
        )


def read_imitation_checkpoint(checkpoint: str | Path) -> tuple[dict, ImitationPPOCfg]:
    """The run config stored in a PHC-X checkpoint and its PPO settings (raises if it is not one)."""
    path = Path(checkpoint)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    data = torch.load(path, map_location="cpu", weights_only=False)
    cfg = (data.get("infos") or {}).get("omnigrasp")
    if not cfg or cfg.get("task") != "imitate":
        raise ValueError(f"{path} is not a PHC-X checkpoint (infos['omnigrasp']['task'] != 'imitate'); "
                         "pass a model_<it>.pt written by `omnigrasp train imitate`")
    ppo = ImitationPPOCfg.from_checkpoint(cfg["ppo"])
    return cfg, ppo


def load_imitation_policy(checkpoint: str | Path, env: ImitationEnv):
    """The deterministic PHC-X policy of a checkpoint for ``env`` (network rebuilt from the checkpoint's config).

    Returns rsl-rl's actor model (its observation normaliser included): ``policy(obs)`` → actions [N, 153].
    """
    _, ppo = read_imitation_checkpoint(checkpoint)
    runner = Runner(env, ppo.runner_dict(env.num_envs), log_dir=None, device=str(env.device))
    runner.load(str(checkpoint), load_cfg={"actor": True}, map_location=str(env.device))
    return runner.get_inference_policy(device=str(env.device))


def export_imitation_policy(checkpoint: str | Path, out: str | Path) -> Path:
    """Write the policy of a PHC-X ``checkpoint`` alone to ``out`` (:func:`~omnigrasp.rl.ppo.policy_checkpoint`: the
    actor with its observation normaliser and the config, no critic or optimizer): what a distillation's teacher,
    ``--evaluate`` and :func:`load_imitation_policy` need, a third of a bounded training state; it cannot be
    resumed. Returns ``out``."""
    read_imitation_checkpoint(checkpoint)  # raises if it is not a PHC-X checkpoint
    return policy_checkpoint(checkpoint, out)
