"""Newton side: the humanoid, the objects' collision shapes, the batched scene and its stepping."""

from ._humanoid_builder import HumanoidHandles, add_humanoid, capsule_frame
from ._humanoid_spec import BodySpec, GeomSpec, HumanoidSpec, HumanoidSpecError, load_humanoid_spec
from ._kinematics import HumanoidKinematics
from ._mjcf import write_humanoid_mjcf
from ._scene import ContactBufferOverflow, Scene, SceneCfg, contact_budget, quiet_iteration_limits

__all__ = [
    "BodySpec",
    "ContactBufferOverflow",
    "GeomSpec",
    "HumanoidHandles",
    "HumanoidKinematics",
    "HumanoidSpec",
    "HumanoidSpecError",
    "Scene",
    "SceneCfg",
    "add_humanoid",
    "capsule_frame",
    "contact_budget",
    "load_humanoid_spec",
    "quiet_iteration_limits",
    "write_humanoid_mjcf",
]
