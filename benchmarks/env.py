"""Full grasp-env throughput (physics + contact sensing + obs/reward/metric kernels + resets), as a ratio to
the physics-only step of the same scene, and end-to-end PPO training samples/s.

The physics-only figure is taken twice: ``physics_steps_per_s`` from a loop of ``scene.simulate()`` after the
env loop (on the state that loop left: fallen humanoids cost the solver more than standing ones), and
``physics_in_env_steps_per_s`` from the env loop's own ``simulate()`` calls, timed on the device; its ratio
``ratio_env_to_physics_same_states`` compares the same physics, so the rest of the env step is all it measures.

    python -m benchmarks.env --envs 1024 4096 8192 --steps 100 --device cuda:0 [--train-envs 4096
        [--train-ppo FIELD=VALUE[,...]]... [--train-profile]]
        [--iterations N --ls-iterations N] [--profile STEPS] [--out FILE]

Every figure is checked before it is reported: observations finite, the worlds moved, and on CUDA the env
step is run once under ``torch.cuda.set_sync_debug_mode("warn")`` to prove it has no host sync (or to name the
source lines that synchronise; ``tests/host_sync.py`` finds the same calls on CPU).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
import warnings

import torch
import warp as wp
import yaml

from benchmarks.physics import solver_load
from omnigrasp.rl.grasp import GraspEnvCfg
from omnigrasp.rl.ppo import UPDATE_DIAGNOSTICS, PPOCfg, on_ppo_iteration
from omnigrasp.sim import SceneCfg


def _sync(env) -> None:
    wp.synchronize_device(env.scene.device)


def _host_syncs(step) -> str | None:
    """Run ``step`` once under torch's CUDA sync check; None if it never synchronised, else where it did
    (the source lines of the synchronising calls, from the check's warnings)."""
    torch.cuda.set_sync_debug_mode("warn")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            step()
    finally:
        torch.cuda.set_sync_debug_mode(0)
    where = sorted({f"{w.filename}:{w.lineno}" for w in caught if "synchronizing CUDA operation" in str(w.message)})
    return f"host sync in env.step at {', '.join(where)}" if where else None


class _PhysicsTimer:
    """Times every ``scene.simulate()`` made inside the ``with`` block, on the states the env step itself
    reaches. On CUDA with Warp events on the scene's stream around each call (no host sync; read after the
    loop), on CPU with the wall clock (Warp's CPU launches are synchronous)."""

    def __init__(self, scene):
        self.scene, self._events, self._cpu_s = scene, [], 0.0
        self._cuda = wp.get_device(scene.device).is_cuda

    def __enter__(self):
        simulate = self.scene.simulate

        def timed() -> None:
            if self._cuda:
                stream = wp.get_stream(self.scene.device)
                start, end = (wp.Event(self.scene.device, enable_timing=True) for _ in range(2))
                stream.record_event(start)
                simulate()
                stream.record_event(end)
                self._events.append((start, end))
            else:
                t = time.perf_counter()
                simulate()
                self._cpu_s += time.perf_counter() - t

        self.scene.simulate = timed
        return self

    def __exit__(self, *exc) -> None:
        del self.scene.simulate  # the instance attribute shadowed the method

    def seconds(self) -> float:
        return self._cpu_s + sum(wp.get_event_elapsed_time(a, b) for a, b in self._events) / 1000.0


def _objects(max_objects: int, device: str = "cpu"):
    from omnigrasp.objects import load_objects

    return load_objects("procedural", "train", limit=max_objects, device=device)


def bench_env(
    num_envs: int, steps: int, device: str, objects, scene: SceneCfg | None = None, profile_steps: int = 0
) -> dict:
    """Time ``steps`` env steps under Gaussian joint actions (σ 0.36) against the physics of the same states;
    with ``profile_steps`` > 0 (CUDA), also the per-kernel time of that many physics steps on the state the env
    loop left (fallen, tangled humanoids: the states PPO trains on, not the standing ones of benchmarks.physics)."""
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg

    t0 = time.perf_counter()
    env = GraspEnv(GraspEnvCfg(num_envs=num_envs, device=device, scene=scene or SceneCfg()), objects=objects)
    build_s = time.perf_counter() - t0
    gen = torch.Generator(device=env.device).manual_seed(0)
    actions = torch.empty(num_envs, env.num_actions, device=env.device)
    for _ in range(5):
        env.step(actions.normal_(0.0, 0.36, generator=gen))
    no_sync = None
    if env.device.type == "cuda":
        syncs = _host_syncs(lambda: env.step(actions.normal_(0.0, 0.36, generator=gen)))
        no_sync = True if syncs is None else syncs
    _sync(env)
    start_root = env.scene.body_pos[:, 0].clone()
    t1 = time.perf_counter()
    with _PhysicsTimer(env.scene) as physics_in_env:
        for _ in range(steps):
            obs, _, _, _ = env.step(actions.normal_(0.0, 0.36, generator=gen))
        _sync(env)
    env_s = time.perf_counter() - t1
    t2 = time.perf_counter()
    for _ in range(steps):
        env.scene.simulate()
    _sync(env)
    physics_s = time.perf_counter() - t2
    finite = bool(torch.isfinite(obs["policy"]).all())
    moved = float((env.scene.body_pos[:, 0] - start_root).norm(dim=-1).mean())
    if not finite or moved == 0.0:
        raise RuntimeError(f"invalid workload: finite obs {finite}, root motion {moved}")
    env_sps = num_envs * steps / env_s
    phys_sps = num_envs * steps / physics_s
    phys_in_env_sps = num_envs * steps / physics_in_env.seconds()
    health = env.scene.check_health()
    extra = {}
    if profile_steps and env.device.type == "cuda":
        from benchmarks.physics import kernel_profile

        extra["profile_training_states"] = kernel_profile(lambda: env.scene.simulate(use_graph=False), profile_steps)
    if env.scene.gather_factorisation:  # the gather factor against MuJoCo-Warp's, on these states and device
        from omnigrasp.sim import mjwarp_patch

        extra["gather_factor_discrepancy"] = mjwarp_patch.factor_discrepancy(env.scene.solver.mjw_model, env.scene.solver.mjw_data)
    return {
        "num_envs": num_envs,
        "steps": steps,
        "objects": len(objects),
        "integrator": env.scene.cfg.integrator,
        "substeps": env.scene.cfg.substeps,
        "iterations": env.scene.cfg.iterations,
        "ls_iterations": env.scene.cfg.ls_iterations,
        **solver_load(env.scene),
        "gather_factorisation": env.scene.gather_factorisation,
        "build_s": build_s,
        "env_steps_per_s": env_sps,
        "physics_steps_per_s": phys_sps,
        "ratio_env_to_physics": env_sps / phys_sps,
        "physics_in_env_steps_per_s": phys_in_env_sps,
        "ratio_env_to_physics_same_states": env_sps / phys_in_env_sps,
        "no_host_sync_in_step": no_sync,
        "episodes_finished": int(env.episodes_finished),
        "nonfinite_resets": health["nonfinite_resets"],
        "overflow_worlds": health["overflow_worlds"],
        **extra,
    }


def bench_training(
    num_envs: int, iterations: int, device: str, objects, scene: SceneCfg | None = None, ppo=None,
    profile_update: bool = False,
) -> dict:
    """PPO training samples/s at ``num_envs`` worlds with ``ppo`` (a ``PPOCfg``; None: the defaults), timed over
    ``iterations`` after warm-up, with rsl-rl's rollout/update split; ``profile_update`` adds :func:`update_profile`."""
    from omnigrasp.rl.grasp import GraspEnv, GraspEnvCfg, grasp_training_runner

    env = GraspEnv(GraspEnvCfg(num_envs=num_envs, device=device, scene=scene or SceneCfg()), objects=objects)
    ppo = ppo or PPOCfg()
    runner = grasp_training_runner(env, ppo)  # sets the process's matmul precision from ppo.tf32_matmul
    runner.learn(1)  # warm-up: allocations, cuBLAS/cuDNN handles
    split = []  # rsl-rl's own host-timed rollout and update times of each iteration, and its update's losses
    on_ppo_iteration(runner, lambda kw: split.append((kw["collect_time"], kw["learn_time"], kw["loss_dict"])))
    torch.cuda.synchronize() if device.startswith("cuda") else None
    t = time.perf_counter()
    runner.learn(iterations)
    torch.cuda.synchronize() if device.startswith("cuda") else None
    elapsed = time.perf_counter() - t
    samples = num_envs * ppo.num_steps_per_env * iterations
    health = env.scene.check_health()  # flushes the count since the scene's last periodic check into the total
    timed = list(split)  # the profiled iteration below is not one of the timed ones
    extra = {"update_profile": update_profile(runner)} if profile_update else {}
    return {
        "num_envs": num_envs,
        "iterations": iterations,
        "horizon": ppo.num_steps_per_env,
        "network": (f"{ppo.rnn_type.upper()} {ppo.rnn_hidden_dim} + " if ppo.rnn_type else "")
        + f"MLP {list(ppo.mlp_hidden_dims)}, critic {list(ppo.critic_hidden_dims or ppo.mlp_hidden_dims)}",
        **{k: getattr(ppo, k) for k in ("tf32_matmul", "host_light_update", "recurrent_update", "schedule",
                                         "learning_rate")},
        "samples_per_s": samples / elapsed,
        "seconds_per_iteration": elapsed / iterations,
        # host clocks without a device sync between the two: GPU work of the rollout may spill into the update
        "rollout_s_per_iteration": sum(c for c, _, _ in timed) / len(timed),
        "update_s_per_iteration": sum(u for _, u, _ in timed) / len(timed),
        # per timed iteration, how far the update moved the policy and whether it replayed the rollout's policy
        # (HostLightPPO's approx_kl, clip_fraction, initial_ratio_error; absent with rsl-rl's own update)
        **{name: [losses[name] for _, _, losses in timed] for name in UPDATE_DIAGNOSTICS if name in timed[0][2]},
        "world_steps": num_envs * ppo.num_steps_per_env * (iterations + 1),
        # worlds that turned non-finite under PPO's first, near-random joint actions, warm-up iteration included
        "nonfinite_resets": env.scene.nonfinite_resets_total,
        "overflow_worlds": health["overflow_worlds"],
        **extra,
    }


def update_profile(runner, top: int = 12) -> dict:
    """One more training iteration with its PPO update (``runner.alg.update``) under the torch profiler: the
    update's wall time, the kernels it launched and their summed device time (a busy fraction well below 1 means
    the update waits on the host: launches, syncs), the aten ops it dispatched, and the ``top`` kernels (CUDA) or
    ops (CPU) by self time."""
    from torch.profiler import ProfilerActivity, profile

    cuda = torch.device(runner.env.device).type == "cuda"
    sync = torch.cuda.synchronize if cuda else (lambda: None)
    original, seen = runner.alg.update, {}

    def profiled():
        sync()
        t = time.perf_counter()
        with profile(activities=[ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if cuda else [])) as prof:
            out = original()
            sync()
        seen["wall_s"], seen["prof"] = time.perf_counter() - t, prof
        return out

    runner.alg.update = profiled
    try:
        runner.learn(1)
    finally:
        runner.alg.update = original
    stats = seen["prof"].key_averages()
    kernels = [e for e in stats if e.self_device_time_total > 0 and not e.key.startswith(("aten::", "autograd::"))]
    device_s = sum(e.self_device_time_total for e in kernels) / 1e6
    ranked = sorted(kernels, key=lambda e: -e.self_device_time_total) if cuda else \
        sorted((e for e in stats if e.key.startswith("aten::")), key=lambda e: -e.self_cpu_time_total)
    runtime = sorted((e for e in stats if e.key.startswith("cuda")), key=lambda e: -e.self_cpu_time_total)
    aten = sorted((e for e in stats if e.key.startswith("aten::")), key=lambda e: -e.count)
    return {
        "wall_s": seen["wall_s"],
        # host side: CUDA runtime calls (launches, syncs, copies) and the most frequent aten ops, with host time
        "runtime_calls": [{"name": e.key, "count": e.count, "cpu_ms": e.self_cpu_time_total / 1e3} for e in runtime[:8]],
        "frequent_aten_ops": [{"name": e.key, "count": e.count, "cpu_ms": e.self_cpu_time_total / 1e3} for e in aten[:12]],
        "kernel_launches": sum(e.count for e in kernels),
        "kernel_time_s": device_s,
        "device_busy_fraction": device_s / seen["wall_s"] if cuda else None,
        "aten_ops": sum(e.count for e in stats if e.key.startswith("aten::")),
        "top": [{"name": e.key[:80], "count": e.count,
                 "self_ms": (e.self_device_time_total if cuda else e.self_cpu_time_total) / 1e3} for e in ranked[:top]],
    }


def ppo_overrides(text: str, option: str = "--train-ppo") -> dict:
    """``"a=1,b=true"`` as PPOCfg field overrides (values parsed as YAML, a float field's value as a float: YAML
    1.1 reads ``2e-5`` as text); exits naming ``option`` and the item that is not a PPOCfg field or value."""
    defaults = {f.name: f.default for f in dataclasses.fields(PPOCfg)}
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or key not in defaults:
            raise SystemExit(f"{option} {text!r}: {item!r} is not FIELD=VALUE with a PPOCfg field ({', '.join(sorted(defaults))})")
        out[key] = yaml.safe_load(value)
        if isinstance(defaults[key], float) and out[key] is not None:
            try:
                out[key] = float(out[key])
            except (TypeError, ValueError):
                raise SystemExit(f"{option} {text!r}: {key} takes a number, got {value!r}") from None
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, nargs="+", default=[4])
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--device", default="cpu")
    p.add_argument("--objects", type=int, default=16, help="procedural training objects to spread over the worlds")
    p.add_argument("--train-envs", type=int, default=0, help="also time PPO training at this many worlds (0: skip)")
    p.add_argument("--train-iterations", type=int, default=3)
    p.add_argument("--out", default=None, help="append JSON lines here as results come")
    p.add_argument("--train-ppo", action="append", default=None, metavar="FIELD=VALUE[,FIELD=VALUE]",
                   help="time training once per use, with these PPOCfg fields changed (e.g. tf32_matmul=false or"
                        " recurrent_update=masked,rnn_type=gru; values in YAML); not given: the defaults")
    p.add_argument("--train-profile", action="store_true",
                   help="after the timed iterations, profile one more iteration's PPO update (torch profiler)")
    p.add_argument("--gather-factorisation", action=argparse.BooleanOptionalAction, default=SceneCfg.gather_factorisation,
                   help="factorise the mass matrix with omnigrasp's gather-form LDL kernels (SceneCfg.gather_factorisation,"
                        " the default); --no-gather-factorisation: MuJoCo-Warp's")
    p.add_argument("--substeps", type=int, default=SceneCfg.substeps, help="integrator substeps per 1/60 s sim step")
    p.add_argument("--iterations", type=int, default=SceneCfg.iterations, help="constraint-solver iterations")
    p.add_argument("--ls-iterations", type=int, default=SceneCfg.ls_iterations, help="line-search iterations")
    p.add_argument("--profile", type=int, default=0, metavar="STEPS",
                   help="also time every kernel of STEPS physics steps on the env loop's final states (CUDA)")
    task_scene = GraspEnvCfg().scene
    p.add_argument("--cone", choices=("elliptic", "pyramidal"), default=task_scene.cone,
                   help="friction cone (default: the grasp env's)")
    p.add_argument("--impratio", type=float, default=task_scene.impratio,
                   help="frictional-to-normal impedance ratio (default: the grasp env's)")
    args = p.parse_args()
    train_variants = [ppo_overrides(v) for v in args.train_ppo or [""]]  # bad fields fail before any build
    scene = SceneCfg(gather_factorisation=args.gather_factorisation,
                     iterations=args.iterations, ls_iterations=args.ls_iterations, substeps=args.substeps,
                     cone=args.cone, impratio=args.impratio)
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    objects = _objects(args.objects, args.device)

    def emit(r: dict) -> None:
        line = json.dumps(r)
        print(line, flush=True)
        if args.out:
            with open(args.out, "a") as f:
                f.write(line + "\n")

    for n in args.envs:
        emit({"bench": "env", "cone": args.cone, "impratio": args.impratio, **bench_env(n, args.steps, args.device, objects, scene, args.profile if n == args.envs[0] else 0)})
    for overrides in train_variants if args.train_envs else []:
        emit({"bench": "train", "ppo_overrides": overrides,
              "gather_factorisation": args.gather_factorisation,
              "solver_iteration_limit": args.iterations, "ls_iterations": args.ls_iterations,
              **bench_training(args.train_envs, args.train_iterations, args.device, objects, scene,
                              PPOCfg(**overrides), args.train_profile)})


if __name__ == "__main__":
    main()
