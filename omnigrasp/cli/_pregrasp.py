"""``omnigrasp objects pregrasp SET``: synthesise, validate and cache a set's pre-grasps; draw them."""

from __future__ import annotations

import sys

from ._parser import add_device_argument, nonnegative_int, positive_float, positive_int


def synthesise_missing_pregrasps(objects, device: str, tag: str) -> None:
    """Before a policy plays on ``objects`` (demo, eval, play): synthesise and lift-test the pre-grasps of those that
    never had them (once, then cached), as training did; its start poses and reward draw on them."""
    from ..grasps import ensure_pregrasps

    built = ensure_pregrasps(objects, device=device)
    if built:
        print(f"{tag} synthesised and lift-tested the pre-grasps of {len(built)} of {len(objects)} objects (cached; "
              "`omnigrasp objects pregrasp SET` builds a whole set)", file=sys.stderr)


def _pregrasp(args) -> int:
    from ..grasps import LiftTestCfg, PreGraspSynthesisCfg, build_pregrasps, render_pregrasps
    from ..objects import load_objects

    objects = load_objects(args.name, args.split, families=args.family, limit=args.limit or None, workers=args.workers,
                           device=args.device)
    cfg = PreGraspSynthesisCfg(seed=args.seed)
    if args.max_grasps is not None:
        cfg.max_grasps = args.max_grasps
    lift = LiftTestCfg(cone=args.cone, impratio=args.impratio)
    report = build_pregrasps(
        objects, cfg=cfg, validate=not args.no_validate, lift_cfg=lift, device=args.device, workers=args.workers,
        use_cache=not args.rebuild,
    )
    with_any = sum(1 for g in report.grasps if g)
    usable = sum(1 for u in report.usable if u)
    kinds: dict[str, int] = {}
    for u in report.usable:
        for g in u:
            kinds[g.meta.get("kind", "?")] = kinds.get(g.meta.get("kind", "?"), 0) + 1
    synth = report.synth_seconds
    per_obj = f"{sum(synth.values()) / len(synth):.2f} s per object" if synth else "all from the cache"
    print(f"{args.name}/{args.split}: {len(objects)} objects, {report.cached} from the cache; synthesis {per_obj}")
    print(f"  with synthesised grasps: {with_any}; with usable grasps: {usable} ({100.0 * usable / max(1, len(objects)):.1f}%)"
          + ("" if args.no_validate else f"; lift test: {report.validated} worlds in {report.lift_seconds:.1f} s"))
    print("  usable grasps by kind: " + (", ".join(f"{k} {v}" for k, v in sorted(kinds.items())) or "none"))
    missing = [n for n, u in zip(report.names, report.usable) if not u]
    if missing:
        more = f" (+{len(missing) - 12} more)" if len(missing) > 12 else ""
        print(f"  no usable grasp (the env uses geometric ones): {', '.join(missing[:12])}{more}")
    if args.show:
        path = render_pregrasps(objects, report.grasps, args.show, per_object=args.per_object)
        print(f"wrote {path}", file=sys.stderr)
    return 0


def register_pregrasp(objects_subparsers) -> None:
    """Add ``pregrasp`` to the ``omnigrasp objects`` subcommands."""
    q = objects_subparsers.add_parser(
        "pregrasp", help="synthesise one- and two-hand pre-grasps of a set, check them in a floating-hand lift test, cache them"
    )
    q.add_argument("name", help="set name (procedural, or one added with `objects add`)")
    q.add_argument("--split", default="all", choices=("train", "val", "test", "all"), help="split")
    q.add_argument("--family", action="append", help="only this family (repeatable; default: every family)")
    q.add_argument("--limit", type=nonnegative_int, default=0,
                   help="at most this many objects, round-robin over families (0: all)")
    add_device_argument(q, "device of the lift test (and of synthesis with --workers 1)")
    q.add_argument("--workers", type=positive_int, help="synthesis processes (default: one per CPU core, at most 8)")
    q.add_argument("--seed", type=int, default=0, help="synthesis seed")
    q.add_argument("--max-grasps", type=positive_int,
                   help="most grasps kept per object (default: PreGraspSynthesisCfg's, 16)")
    q.add_argument("--no-validate", action="store_true", help="skip the lift test (keep every synthesised grasp)")
    q.add_argument("--cone", default="elliptic", choices=("elliptic", "pyramidal"), help="friction cone of the lift test")
    q.add_argument("--impratio", type=positive_float, default=10.0,
                   help="friction impedance ratio of the lift test (MuJoCo's impratio, no unit)")
    q.add_argument("--rebuild", action="store_true", help="synthesise and validate again even where cached")
    q.add_argument("--show", metavar="FILE.png", help="draw hands and objects (first 24 objects) to a PNG")
    q.add_argument("--per-object", type=positive_int, default=3, help="grasps per object in --show")
    q.set_defaults(func=_pregrasp)
