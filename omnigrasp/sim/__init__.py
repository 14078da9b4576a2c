"""Newton side: the humanoid, the objects' collision shapes, the batched scene and its stepping."""

from ._humanoid_builder import HumanoidHandles, add_humanoid
from ._humanoid_spec import BodySpec, GeomSpec, HumanoidSpec, HumanoidSpecError, load_humanoid_spec
from ._kinematics import HumanoidKinematics
from ._scene import ContactBufferOverflow, Scene, SceneCfg, contact_budget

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
    "contact_budget",
    "load_humanoid_spec",
]
