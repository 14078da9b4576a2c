"""Print which Python packages the device machine has (the bundle adds Warp, Newton, rsl-rl, ...)."""

import importlib
import importlib.util

for name in ("torch", "numpy", "scipy", "yaml", "tqdm", "matplotlib", "tensorboard", "PIL", "warp", "newton",
             "mujoco", "mujoco_warp", "rsl_rl", "tensordict", "trimesh", "coacd", "git", "pxr"):
    if importlib.util.find_spec(name) is None:
        print(f"{name:12s} MISSING")
    else:
        mod = importlib.import_module(name)
        print(f"{name:12s} {getattr(mod, '__version__', 'ok')}")
