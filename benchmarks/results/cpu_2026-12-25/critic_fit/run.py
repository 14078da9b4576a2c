"""Critic fit under rsl-rl's clipped raw-unit value loss (MODE rsl) vs PHC's normalised, unclipped one (MODE phc).

    python benchmarks/results/cpu_2026-12-25/critic_fit/run.py MODE ITERATIONS    # writes /tmp/vexp/MODE.json

32 worlds, 16 procedural clips, the bounded PHC-X network, 10 behaviour-cloning iterations, then ITERATIONS PPO
iterations of 32 steps; before each update, the rollout's mean value, mean return and explained variance.
"""

import json
import sys
import time


def main() -> None:
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    import torch

    from omnigrasp.motion_prior.training import ImitationTrainCfg, bounded_imitation_ppo_cfg, train_imitation
    from omnigrasp.rl.imitation import ImitationEnvCfg
    from omnigrasp.rl.ppo import update as upd

    mode, iters = sys.argv[1], int(sys.argv[2])
    records = []
    original = upd.HostLightPPO.update

    def update(self):
        st = self.storage
        v, r = st.values.flatten(), st.returns.flatten()
        rec = {"value_mean": float(v.mean()), "return_mean": float(r.mean()), "return_max": float(r.max()),
               "explained_variance": float(1.0 - torch.var(r - v) / torch.var(r).clamp_min(1e-8)),
               "reward_mean": float(st.rewards.mean()), "done_rate": float(st.dones.float().mean())}
        out = original(self)
        rec["value_loss"] = float(out["value"])
        records.append(rec)
        print(mode, len(records), json.dumps({k: round(x, 4) for k, x in rec.items()}), flush=True)
        return out

    upd.HostLightPPO.update = update
    ppo = bounded_imitation_ppo_cfg(num_steps_per_env=32, logger="jsonl", save_interval=1000,
                                    value_normalization=(mode == "phc"), clip_value_loss=(mode != "phc"))
    env = ImitationEnvCfg(num_envs=32, device="cpu", procedural_clips=16, seed=0)
    cfg = ImitationTrainCfg(env=env, ppo=ppo, max_iterations=iters, run_dir=f"/tmp/vexp/{mode}", bc_iterations=10)
    t = time.perf_counter()
    train_imitation(cfg)
    with open(f"/tmp/vexp/{mode}.json", "w") as f:
        json.dump(records, f)
    print(mode, "done", round(time.perf_counter() - t), "s")


if __name__ == "__main__":
    main()
