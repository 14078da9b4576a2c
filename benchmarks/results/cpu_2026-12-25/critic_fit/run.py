"""Critic fit under rsl-rl's clipped raw-unit value loss vs PHC's normalised, unclipped one (CPU, small)."""
import json, sys, time
import torch
from omnigrasp.warp_setup import quiet_warp
quiet_warp()
from omnigrasp.rl.ppo import update as upd
from omnigrasp.rl.imitation import ImitationEnvCfg
from omnigrasp.motion_prior.training import ImitationTrainCfg, bounded_imitation_ppo_cfg, train_imitation

mode = sys.argv[1]
iters = int(sys.argv[2])
records = []
orig = upd.HostLightPPO.update
def update(self):
    st = self.storage
    v, r = st.values.flatten(), st.returns.flatten()
    ev = 1.0 - torch.var(r - v) / torch.var(r).clamp_min(1e-8)
    rec = {"value_mean": float(v.mean()), "return_mean": float(r.mean()), "return_max": float(r.max()),
           "explained_variance": float(ev), "reward_mean": float(st.rewards.mean()),
           "done_rate": float(st.dones.float().mean())}
    out = orig(self)
    rec["value_loss"] = float(out.get("value", float("nan"))) if isinstance(out, dict) else None
    records.append(rec)
    print(mode, len(records), json.dumps({k: round(x, 4) for k, x in rec.items() if x is not None}), flush=True)
    return out
upd.HostLightPPO.update = update
ppo = bounded_imitation_ppo_cfg(num_steps_per_env=32, logger="jsonl", save_interval=1000,
                                value_normalization=(mode == "phc"), clip_value_loss=(mode != "phc"))
env = ImitationEnvCfg(num_envs=32, device="cpu", procedural_clips=16, seed=0)
cfg = ImitationTrainCfg(env=env, ppo=ppo, max_iterations=iters, run_dir=f"/tmp/vexp/{mode}", bc_iterations=10)
t = time.perf_counter()
train_imitation(cfg)
json.dump(records, open(f"/tmp/vexp/{mode}.json", "w"))
print(mode, "done", round(time.perf_counter() - t), "s")
