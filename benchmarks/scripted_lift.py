"""Can the humanoid lift what the grasp reward asks it to? A scripted controller on the task env's own physics.

Every world starts at a pre-grasp (``StartCfg(pregrasp_share=1)``, hands exactly there), then: hold until the
grasp phase ends, close the fingers to the grasp's closing angles (``PreGrasp.meta["close_q"]``, scaled by
``--squeeze``) over ``--close-steps`` steps, and from there follow the lift protocol's reference with the
wrists (the trunk and arms solved by inverse kinematics every step, ``omnigrasp.motion.ReachSolver``). No
learning: this bounds what a policy can reach under the physics settings. Prints one JSON line: per contact
model the mean episode return and length, the share of episodes that lift (object > 3 cm up and in hand contact for 0.5 s: Succ_grasp) and that
follow the whole 30 cm lift and 3 s hold within 0.25 m (Succ_traj), and the env's steps/s.

    python -m benchmarks.scripted_lift --envs 8 --objects 8 --device cpu
    python -m benchmarks.scripted_lift --envs 1024 --objects 8 --device cuda:0 --contact elliptic:10 pyramidal:1
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from omnigrasp.motion import ReachSolver
from omnigrasp.rl.grasp import GraspEnv, StartCfg, eval_grasp_env_cfg
from omnigrasp.rotations import quat_to_matrix
from omnigrasp.sim import SceneCfg


def scripted_lift(env: GraspEnv, *, close_steps: int, squeeze: float, ik_iters: int, closure: str = "grasp") -> dict:
    """Run one episode per world with the scripted controller; returns the episode metrics (means)."""
    dev, n, spec = env.device, env.num_envs, env.spec
    solver = ReachSolver(spec, device=dev)
    groups = spec.groups()
    hand_dofs = [torch.tensor(groups[g]["dofs"], device=dev) for g in ("left_hand", "right_hand")]
    o = env.world_object
    grasp = env.start_bank.grasp[o, env.start_candidate]
    pre_q = torch.zeros(n, 2, 45, device=dev)
    close_q = torch.zeros(n, 2, 45, device=dev)
    for w in range(n):
        g = env.pregrasps[int(o[w])][int(grasp[w])]
        pre_q[w] = torch.as_tensor(g.finger_q, device=dev)
        close_q[w] = torch.as_tensor(g.meta.get("close_q", g.finger_q), dtype=torch.float32, device=dev)
    if closure == "synergy":  # the hands' open → power synergy (JointActionCfg.hand_synergy), not the grasp's own angles
        from omnigrasp.motion import GRASP_SYNERGIES, mirror_angles, synergy_templates

        t = synergy_templates().to(dev)
        closing = t[GRASP_SYNERGIES.index("power")] - t[GRASP_SYNERGIES.index("open")]
        direction = torch.stack([closing, mirror_angles(closing)])[None]
        squeeze_q = pre_q + squeeze * direction
    else:
        squeeze_q = pre_q + squeeze * (close_q - pre_q)
    hands = env.pregrasp_hands.clone()
    wrist_slots = [30, 31]
    start_wrist_pos = env.pregrasp_pos[:, wrist_slots].clone()
    start_wrist_mat = quat_to_matrix(env.pregrasp_rot[:, wrist_slots])
    start_ref_z = env.trajectories.current(env._frame).positions[:, 2].clone()
    root_pos = env.scene.body_pos[:, 0].clone()
    root_mat = torch.eye(3, device=dev).expand(n, 3, 3)
    lam = env.cfg.reward.grasp_step(env.scene.cfg.policy_dt)
    zero = torch.zeros(n, env.num_actions, device=dev)
    done_any = torch.zeros(n, dtype=torch.bool, device=dev)
    results = {k: torch.full((n,), float("nan"), device=dev) for k in ("succ_grasp", "succ_traj", "ttr", "e_pos")}
    ret = torch.zeros(n, device=dev)
    length = torch.zeros(n, device=dev)
    for t in range(env.max_episode_length):
        targets = env.scene.pd_targets
        step = t + 1
        if closure == "none":  # the baseline: hold the start pose (zero delta actions)
            pass
        elif step > lam - close_steps // 2:
            f = min(1.0, (step - (lam - close_steps // 2)) / close_steps)
            for s in range(2):
                q = pre_q[:, s] + f * (squeeze_q[:, s] - pre_q[:, s])
                targets[:, hand_dofs[s]] = torch.where(hands[:, s : s + 1], q, targets[:, hand_dofs[s]])
        if step > lam and closure != "none":
            ref_z = env.trajectories.current(env._frame).positions[:, 2]
            lift = (ref_z - start_ref_z)[:, None, None] * torch.tensor([0.0, 0.0, 1.0], device=dev)
            q, _, _ = solver.solve(root_pos, root_mat, start_wrist_pos + lift, start_wrist_mat, hands, iters=ik_iters)
            fingers = torch.cat([targets[:, d] for d in hand_dofs], dim=1)
            body = torch.ones(spec.dof_count, dtype=torch.bool, device=dev)
            for d in hand_dofs:
                body[d] = False
            targets[:, body] = q[:, body]
            for s, d in enumerate(hand_dofs):
                targets[:, d] = fingers[:, 45 * s : 45 * (s + 1)]
        _, reward, _, _ = env.step(zero)
        live = ~done_any
        ret += torch.where(live, reward, torch.zeros_like(reward))
        length += live.float()
        fin = env.last_episode_metrics
        for k in results:
            results[k] = torch.where(env.last_done & ~done_any, fin[k], results[k])
        done_any |= env.last_done
        if bool(done_any.all()):
            break
    out = {k: float(torch.nanmean(v)) if torch.isfinite(v).any() else 0.0 for k, v in results.items()}
    out["episode_return"] = float(ret.mean())
    out["episode_steps"] = float(length.mean())
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--objects", type=int, default=8, help="first N objects of the procedural train split")
    p.add_argument("--device", default="cpu")
    p.add_argument("--contact", nargs="+", default=["elliptic:10"], metavar="CONE:IMPRATIO",
                   help="contact models to compare, e.g. elliptic:10 pyramidal:1")
    p.add_argument("--close-steps", type=int, default=10, help="policy steps the fingers take to close")
    p.add_argument("--squeeze", type=float, default=1.2, help="finger targets go this far toward close_q (1: exactly)")
    p.add_argument("--ik-iters", type=int, default=20, help="inverse-kinematics iterations per step while lifting")
    p.add_argument("--closure", choices=("grasp", "synergy", "none"), default="grasp",
                   help="close toward each grasp's own closing angles, or along the generic open → power synergy; none: "
                        "hold the start pose throughout (the baseline the reward must rank below a lift)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    out = {"envs": args.envs, "objects": args.objects, "device": args.device, "squeeze": args.squeeze,
           "closure": args.closure, "runs": []}
    for spec in args.contact:
        cone, impratio = spec.split(":")
        cfg = eval_grasp_env_cfg(
            num_envs=args.envs, device=args.device, protocol="lift", max_objects=args.objects, seed=args.seed,
            scene=SceneCfg(on_overflow="warn", cone=cone, impratio=float(impratio)),
            start=StartCfg(pregrasp_share=1.0, retract_max=0.0, pregrasp_lead_s=None),  # episodes from step 0
        )
        env = GraspEnv(cfg)
        t = time.perf_counter()
        res = scripted_lift(env, close_steps=args.close_steps, squeeze=args.squeeze, ik_iters=args.ik_iters,
                            closure=args.closure)
        res["seconds"] = round(time.perf_counter() - t, 1)
        res["pregrasp_starts"] = float(env.pregrasp_start.float().mean())
        out["runs"].append({"cone": cone, "impratio": float(impratio), "closure": args.closure, "squeeze": args.squeeze, **res})
        print(json.dumps(out["runs"][-1]), flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
