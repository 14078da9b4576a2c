"""The trained grasp critic's fit on its own rollouts: mean value vs mean return and explained variance.

    python benchmarks/results/cpu_2026-12-25/critic_fit/grasp_run.py STATE PROTOCOL ITERATIONS   # /tmp/gexp/PROTOCOL.json

16 worlds on the first 16 training objects; with PROTOCOL generated, the paper's paths at a quarter of their pace.
"""

import json
import sys


def main() -> None:
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    import torch

    from omnigrasp.rl.grasp import TrainCfg, train_grasp, train_grasp_env_cfg
    from omnigrasp.rl.grasp.trajectories import generator_trajectory_cfg
    from omnigrasp.rl.ppo import PPOCfg
    from omnigrasp.rl.ppo import update as upd

    state, protocol, iters = sys.argv[1], sys.argv[2], int(sys.argv[3])
    records = []
    original = upd.HostLightPPO.update

    def update(self):
        st = self.storage
        v, r = st.values.flatten(), st.returns.flatten()
        rec = {"value_mean": float(v.mean()), "return_mean": float(r.mean()), "return_max": float(r.max()),
               "explained_variance": float(1.0 - torch.var(r - v) / torch.var(r).clamp_min(1e-8)),
               "value_rmse": float((r - v).pow(2).mean().sqrt()), "return_std": float(r.std())}
        records.append(rec)
        print(len(records), json.dumps({k: round(x, 3) for k, x in rec.items()}), flush=True)
        return original(self)

    upd.HostLightPPO.update = update
    env = train_grasp_env_cfg()
    env.num_envs, env.device, env.protocol, env.max_objects = 16, "cpu", protocol, 16
    if protocol == "generated":
        env.trajectory = generator_trajectory_cfg("paper", 0.25)
    cfg = TrainCfg(env=env, ppo=PPOCfg(logger="jsonl", save_interval=1000), max_iterations=iters,
                   run_dir="/tmp/gexp/run", resume=state, action="joint")
    train_grasp(cfg)
    with open(f"/tmp/gexp/{protocol}.json", "w") as f:
        json.dump(records, f)


if __name__ == "__main__":
    main()
