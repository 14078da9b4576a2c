import numpy as np, torch
from omnigrasp.warp_setup import quiet_warp
quiet_warp()
from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg
env = ImitationEnv(ImitationEnvCfg(num_envs=32, device="cpu", procedural_clips=400, max_clips=64, terminate_distance=None,
                                   max_episode_length_s=3.0, seed=3))
names = list(env.scene.spec.body_names) if hasattr(env.scene.spec, "body_names") else None
env.reset() if hasattr(env, "reset") else None
errs = []
for t in range(60):
    with torch.inference_mode():
        env.step(env.reference_actions())
    errs.append((env.scene.body_pos - env._ref_pos).norm(dim=-1).clone())
e = torch.stack(errs).numpy()  # [T, N, B]
toes = [i for i, n in enumerate(names) if "Toe" in n]
keep = [i for i in range(e.shape[2]) if i not in toes]
def first(mask):
    return np.where(mask.any(0), mask.argmax(0), e.shape[0])
all_b = first(e.max(2) > 0.25); no_toes = first(e[:, :, keep].max(2) > 0.25)
print("bodies", e.shape[2], "toes", [names[i] for i in toes])
print("first step past 0.25 m, all bodies: median", np.median(all_b), "mean", all_b.mean(), "| toes left out: median", np.median(no_toes), "mean", no_toes.mean())
arg = e.argmax(2)
at = [names[arg[s, w]] for w, s in enumerate(all_b) if s < e.shape[0]]
from collections import Counter
print("farthest body at that step:", Counter(at).most_common(6))
