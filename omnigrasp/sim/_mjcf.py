"""MJCF export of the humanoid, so users can open it in MuJoCo's viewer."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ._humanoid_spec import HumanoidSpec


def _fmt(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def humanoid_mjcf(spec: HumanoidSpec, *, floor: bool = True) -> str:
    """The humanoid as an MJCF document: the same bodies, hinges, limits, armature, masses and PD gains.

    Each 3-DoF joint becomes three hinges (x, y, z of the parent-aligned frame), each driven by a
    position actuator with the table's kp / kd, its P + D torque limited to the table's effort limit.
    Densities give the masses; self-collision excludes every pair inside a ``self_collision_groups`` entry, as
    the simulation does (MuJoCo already filters parent–child pairs).
    """
    from ._scene import SceneCfg

    sim = SceneCfg()  # the simulation's integrator and step, so MuJoCo's viewer behaves as our worlds do
    root = ET.Element("mujoco", model=spec.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=f"{sim.integrator_dt:.6g}", integrator=sim.integrator)
    default = ET.SubElement(root, "default")
    limit = {} if spec.effort_limit is None else {"actuatorfrcrange": f"{-spec.effort_limit:g} {spec.effort_limit:g}"}
    ET.SubElement(default, "joint", armature=f"{spec.armature:g}", **limit)
    ET.SubElement(default, "geom", friction=f"{spec.friction:g} 0.005 0.0001")
    world = ET.SubElement(root, "worldbody")
    if floor:
        ET.SubElement(world, "geom", name="floor", type="plane", size="0 0 0.05", rgba="0.3 0.3 0.35 1")
        ET.SubElement(world, "light", pos="0 0 3", dir="0 0 -1", directional="true")
    elements: dict[str, ET.Element] = {}
    for i, body in enumerate(spec.bodies):
        parent_el = world if body.parent is None else elements[body.parent]
        pos = (0.0, 0.0, spec.root_height) if i == 0 else body.pos
        el = ET.SubElement(parent_el, "body", name=body.name, pos=_fmt(pos))
        elements[body.name] = el
        if i == 0:
            ET.SubElement(el, "freejoint", name=f"{body.name}_root")
        else:
            lim = body.range_rad
            for k, axis in enumerate(("x", "y", "z")):
                ET.SubElement(
                    el,
                    "joint",
                    name=f"{body.name}_{axis}",
                    type="hinge",
                    axis=_fmt(np.eye(3)[k]),
                    range=_fmt(lim[k]),
                )
        g = body.geom
        if g.type == "capsule":
            ET.SubElement(
                el, "geom", name=f"{body.name}_geom", type="capsule", fromto=_fmt(g.fromto), size=f"{g.radius:g}",
                density=f"{body.density:g}",
            )
        else:
            ET.SubElement(
                el, "geom", name=f"{body.name}_geom", type="box", pos=_fmt(g.at), size=_fmt(g.half),
                density=f"{body.density:g}",
            )
    contact = ET.SubElement(root, "contact")
    for group in spec.self_collision_groups:
        for i, a in enumerate(group):
            for b in group[i + 1 :]:
                ET.SubElement(contact, "exclude", body1=a, body2=b)
    actuator = ET.SubElement(root, "actuator")
    for body in spec.bodies[1:]:
        for axis in ("x", "y", "z"):
            ET.SubElement(
                actuator, "position", name=f"{body.name}_{axis}", joint=f"{body.name}_{axis}",
                kp=f"{body.kp:g}", kv=f"{body.kd:g}",
            )
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def write_humanoid_mjcf(spec: HumanoidSpec, path: str | Path) -> Path:
    """Write :func:`humanoid_mjcf` to ``path`` (parent folders are created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(humanoid_mjcf(spec) + "\n")
    return path


