"""Does leaving the toes out of the imitation termination (PHC-X's reset_bodies) change when episodes end?

    python benchmarks/results/cpu_2026-12-25/toes_termination.py

32 worlds of the first 64 procedural clips driven by the kinematic tracker (PD targets at the reference's next
hinge angles) with termination off: the first step at which the farthest body is 0.25 m from its reference, with
and without the toes, and which body is the farthest then.
"""

from collections import Counter


def main() -> None:
    from omnigrasp.warp_setup import quiet_warp

    quiet_warp()
    import numpy as np
    import torch

    from omnigrasp.rl.imitation import ImitationEnv, ImitationEnvCfg

    env = ImitationEnv(ImitationEnvCfg(num_envs=32, device="cpu", procedural_clips=400, max_clips=64,
                                       terminate_distance=None, max_episode_length_s=3.0, seed=3))
    names = list(env.scene.spec.body_names)
    errors = []
    for _ in range(60):
        with torch.inference_mode():
            env.step(env.reference_actions())
        errors.append((env.scene.body_pos - env._ref_pos).norm(dim=-1).clone())
    e = torch.stack(errors).numpy()  # [steps, worlds, bodies]
    toes = [i for i, n in enumerate(names) if "Toe" in n]
    keep = [i for i in range(e.shape[2]) if i not in toes]

    def first(mask):
        return np.where(mask.any(0), mask.argmax(0), e.shape[0])

    all_bodies, no_toes = first(e.max(2) > 0.25), first(e[:, :, keep].max(2) > 0.25)
    print("toes:", [names[i] for i in toes])
    print("first step past 0.25 m, all bodies: median", np.median(all_bodies), "mean", all_bodies.mean(),
          "| toes left out: median", np.median(no_toes), "mean", no_toes.mean())
    farthest = e.argmax(2)
    at = [names[farthest[s, w]] for w, s in enumerate(all_bodies) if s < e.shape[0]]
    print("farthest body at that step:", Counter(at).most_common(6))


if __name__ == "__main__":
    main()
