"""``omnigrasp info``: the humanoid's summary, or its MJCF."""

from __future__ import annotations

import json


def humanoid_summary(path: str | None = None) -> dict:
    """Bodies, actuated DoF, total mass, hand bodies and joint groups of a humanoid table."""
    from ..sim import load_humanoid_spec

    spec = load_humanoid_spec(path)
    groups = spec.groups()
    names = spec.body_names
    return {
        "name": spec.name,
        "source": str(spec.source),
        "bodies": spec.body_count,
        "actuated_dof": spec.dof_count,
        "joints": spec.joint_count,
        "total_mass_kg": round(spec.total_mass, 3),
        "hand_bodies": {
            "left": [names[i] for i in spec.hand_bodies("L")],
            "right": [names[i] for i in spec.hand_bodies("R")],
        },
        "joint_groups": {k: {"bodies": [names[i] for i in v["bodies"]], "dof_count": len(v["dofs"])} for k, v in groups.items()},
    }


def _run(args) -> int:
    if args.mjcf:
        from ..sim import load_humanoid_spec, write_humanoid_mjcf

        path = write_humanoid_mjcf(load_humanoid_spec(args.humanoid), args.mjcf)
        print(f"wrote {path} (open it with: python -m mujoco.viewer --mjcf {path})")
        return 0
    info = humanoid_summary(args.humanoid)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"humanoid      {info['name']}  ({info['source']})")
    print(f"bodies        {info['bodies']}")
    print(f"actuated DoF  {info['actuated_dof']}  ({info['joints']} joints x 3 hinges, free root)")
    print(f"total mass    {info['total_mass_kg']:.2f} kg")
    print(f"left hand     {', '.join(info['hand_bodies']['left'])}")
    print(f"right hand    {', '.join(info['hand_bodies']['right'])}")
    print("joint groups:")
    for k, v in info["joint_groups"].items():
        print(f"  {k:<12} {len(v['bodies']):>2} bodies, {v['dof_count']:>3} DoF")
    return 0


def register(sub) -> None:
    p = sub.add_parser("info", help="print the humanoid's summary or write it as MJCF")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--mjcf", metavar="FILE", help="write the humanoid as MJCF to FILE")
    p.add_argument("--humanoid", metavar="YAML", help="another humanoid table (default: the shipped SMPL-X one)")
    p.set_defaults(func=_run)
