"""What does an iteration limit of the constraint solver cost in accuracy? One integrator step from the same states
solved with each limit and with a converged solve, compared.

GraspEnv worlds run random actions (joint targets, σ 0.36, the start of joint-space PPO; ``--latent``: the shipped
motion prior's decoder) at the scene's default limit. Every ``--every`` policy steps, from the state of that moment
(warm start included), one integrator step is solved with each limit of ``--limits`` (line-search iterations the
same) and with the reference limit (``--reference``, line search 50), which converges to the solver tolerance. The
joint velocities after the step are compared with the reference's: the humanoid's and the object's largest
|Δq̇| per world, against the largest velocity change of that step. Prints one JSON line per limit.

    python benchmarks/solver_iterations.py --limits 3 5 10            # 8 worlds, 150 policy steps on CPU
    python benchmarks/solver_iterations.py --latent --limits 5 10
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import warp as wp

from benchmarks.integrator_stability import add_random_action_arguments, random_action_env
from omnigrasp.sim import SceneCfg
from omnigrasp.warp_setup import quiet_warp


class OneStepProbe:
    """Solves one integrator step of a scene from its current state under a given iteration limit, then puts the
    solver back as it was (warm start and limits), so the scene steps on unchanged."""

    def __init__(self, scene):
        self.scene = scene
        self.opt = scene.solver.mjw_model.opt
        self.data = scene.solver.mjw_data
        self.out = scene.model.state()
        self.warmstart = wp.clone(self.data.qacc_warmstart)
        self.limits = (self.opt.iterations, self.opt.ls_iterations)

    def __call__(self, iterations: int, ls_iterations: int) -> tuple[np.ndarray, np.ndarray]:
        """Joint velocities [N, dofs per world] after one step, and each world's solver iterations."""
        s = self.scene
        wp.copy(self.warmstart, self.data.qacc_warmstart)
        self.opt.iterations, self.opt.ls_iterations = iterations, ls_iterations
        try:
            s.solver.step(s.state_0, self.out, s.control, s.contacts, s.cfg.integrator_dt)
            # copies: on CPU .numpy() aliases the arrays, which the next solve overwrites
            qd = self.out.joint_qd.numpy().reshape(s.cfg.num_worlds, s.dofs_per_world).copy()
            niter = self.data.solver_niter.numpy().copy()
        finally:
            wp.copy(self.data.qacc_warmstart, self.warmstart)
            self.opt.iterations, self.opt.ls_iterations = self.limits
        return qd, niter


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--limits", type=int, nargs="+", default=[3, 5, 10], help="iteration limits to compare")
    p.add_argument("--reference", type=int, default=100, help="iteration limit of the converged solve")
    p.add_argument("--every", type=int, default=3, help="probe every this many policy steps")
    add_random_action_arguments(p, steps=150)
    args = p.parse_args(argv)
    quiet_warp()
    env, random_action = random_action_env(args, SceneCfg(on_overflow="warn", health_check_interval=0))
    scene = env.scene
    probe = OneStepProbe(scene)
    humanoid = slice(0, scene.dof_qd_slice.stop)
    rows = {lim: [] for lim in args.limits}  # per probe: (niter, humanoid |Δq̇|, object |Δq̇|) per world
    change, ref_iters, repeat_diff = [], [], 0.0
    for step in range(args.steps):
        if step % args.every == 0 and step > 0:
            before = scene.joint_qd_all.cpu().numpy().copy()
            ref, niter_ref = probe(args.reference, 50)
            again, _ = probe(args.reference, 50)
            repeat_diff = max(repeat_diff, float(np.abs(again - ref).max()))
            ref_iters.append(niter_ref)
            change.append(np.abs(ref - before)[:, humanoid].max(axis=1))
            for lim in args.limits:
                qd, niter = probe(lim, lim)
                err = np.abs(qd - ref)
                rows[lim].append((niter, err[:, humanoid].max(axis=1), err[:, humanoid.stop :].max(axis=1)))
        env.step(random_action())
    ref_iters = np.concatenate(ref_iters)
    change = np.concatenate(change)
    common = {
        "actions": "latent" if args.latent else f"joint σ {args.sigma}", "worlds": args.envs, "policy_steps": args.steps,
        "world_steps_probed": int(ref_iters.size), "reference_limit": args.reference,
        "reference_iterations_mean": float(ref_iters.mean()), "reference_iterations_max": int(ref_iters.max()),
        "reference_repeat_max_abs_diff": repeat_diff,
        "step_velocity_change_p50": float(np.median(change)), "step_velocity_change_max": float(change.max()),
    }
    print(json.dumps(common))
    for lim in args.limits:
        niter = np.concatenate([r[0] for r in rows[lim]])
        hum = np.concatenate([r[1] for r in rows[lim]])
        obj = np.concatenate([r[2] for r in rows[lim]])
        print(json.dumps({
            "limit": lim, "at_limit_fraction": float((niter >= lim).mean()),
            "humanoid_dqd_p99": float(np.quantile(hum, 0.99)), "humanoid_dqd_max": float(hum.max()),
            "object_dqd_p99": float(np.quantile(obj, 0.99)), "object_dqd_max": float(obj.max()),
            "humanoid_dqd_max_relative_to_step_change": float((hum / np.maximum(change, 1e-9)).max()),
        }))


if __name__ == "__main__":
    main()
