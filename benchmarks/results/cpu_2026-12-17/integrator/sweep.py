"""8 worlds x 300 random joint-action policy steps in GraspEnv (lift protocol), per integrator/substeps."""
import sys, time, torch
from dataclasses import replace
from omnigrasp.rl.grasp_env import GraspEnv, GraspEnvCfg
from omnigrasp.sim import SceneCfg
integ, sub, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
steps = int(sys.argv[4]) if len(sys.argv) > 4 else 300
cfg = GraspEnvCfg(num_envs=8, seed=seed, protocol="lift", max_objects=8,
                  scene=SceneCfg(on_overflow="warn", integrator=integ, substeps=sub))
env = GraspEnv(cfg)
g = torch.Generator().manual_seed(seed)
peak = 0.0; t0 = time.time(); peaks = []
for i in range(steps):
    a = torch.randn(8, env.num_actions, generator=g) * 0.36
    env.step(a)
    p = env.scene.joint_qd_all.abs().max().item(); peak = max(peak, p); peaks.append(p)
h = env.scene.check_health()
print(f"{integ} sub={sub} seed={seed}: max|qd| {peak:.1f} rad/s, p99 {sorted(peaks)[int(.99*len(peaks))]:.1f}, health {h}, {time.time()-t0:.0f}s", flush=True)
