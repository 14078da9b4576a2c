"""``omnigrasp objects``: list, describe, add, build and remove object sets; draw contact sheets."""

from __future__ import annotations

import json
import sys

from ._parser import CliError, add_device_argument, nonnegative_float, nonnegative_int, positive_float, positive_int


def _fmt_cm(lo, hi) -> str:
    return "-" if lo is None else f"{100 * lo:.1f}–{100 * hi:.1f}"


def _fmt_parts(d: dict) -> str:
    if not d.get("hulls_known"):
        return "not built"
    text = f"{d['hulls_min']}–{d['hulls_max']} (mean {d['hulls_mean']:g})"
    if d["hulls_known"] < d["count"]:
        text += f", {d['hulls_known']}/{d['count']} known"
    return text


def _list(args) -> int:
    from ..objects import describe_object_set, object_set_names

    sets = [describe_object_set(name) for name in object_set_names()]
    if args.json:
        print(json.dumps(sets, indent=2))
        return 0
    print(f"{'NAME':<16} {'KIND':<11} {'OBJECTS':>7}  {'TRAIN/VAL/TEST':<15} {'FAMILIES':>8}  {'SIZE cm':<11} {'CACHED':>9}  PARTS")
    for d in sets:
        s = d["splits"]
        tvt = f"{s.get('train', 0)}/{s.get('val', 0)}/{s.get('test', 0)}"
        print(
            f"{d['name']:<16} {d['kind']:<11} {d['count']:>7}  {tvt:<15} {len(d['families']):>8}  "
            f"{_fmt_cm(d['size_min_m'], d['size_max_m']):<11} {d['cached']:>4}/{d['count']:<4}  {_fmt_parts(d)}"
        )
    return 0


def _show(args) -> int:
    from ..objects import describe_object_set, load_objects, render_contact_sheet

    d = describe_object_set(args.name, args.split)
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        s = d["splits"]
        split_txt = ", ".join(f"{k} {s[k]}" for k in ("train", "val", "test") if k in s)
        print(f"{d['name']}: {d['count']} objects ({split_txt}); {d['source']}")
        print(f"longest side {_fmt_cm(d['size_min_m'], d['size_max_m'])} cm; convex parts {_fmt_parts(d)}")
        hint = "" if d["cached"] == d["count"] else f"  (build them: omnigrasp objects build {d['name']})"
        print(f"cached {d['cached']} of {d['count']}{hint}")
        print(f"\n{'FAMILY':<14} {'OBJECTS':>7}  {'SIZE cm':<11}  PARTS")
        for fam, f in d["families"].items():
            print(f"{fam:<14} {f['count']:>7}  {_fmt_cm(f['size_min_m'], f['size_max_m']):<11}  {_fmt_parts(f)}")
        for file, msg in d.get("failed", {}).items():
            print(f"failed: {file}: {msg}")
    if args.png:
        objs = load_objects(args.name, args.split, families=args.family, limit=args.limit or None, workers=args.workers)
        path = render_contact_sheet(objs, args.png, style=args.style, title=f"{args.name} / {args.split}: {len(objs)} objects")
        print(f"wrote {path} ({len(objs)} objects)", file=sys.stderr if args.json else sys.stdout)
    return 0


def _check_add(args) -> None:
    """Before the device is resolved and any file is processed: the settings, the set name and the folder."""
    from ..objects import ProcessCfg, check_new_object_set

    try:
        args.process_cfg = ProcessCfg(
            scale=args.scale,
            up_axis=args.up,
            threshold=args.threshold,
            convex_tolerance=args.convex_tolerance,
            max_hulls=args.max_hulls,
            max_hull_vertices=args.max_hull_vertices,
        )
    except ValueError as err:  # a setting out of its range
        raise CliError(str(err)) from None
    check_new_object_set(args.name, args.folder, val=args.val, test=args.test, overwrite=args.force)


def _add(args) -> int:
    from ..objects import add_object_set

    cfg = args.process_cfg
    d = add_object_set(
        args.name, args.folder, cfg=cfg, val=args.val, test=args.test, seed=args.seed, overwrite=args.force,
        workers=args.workers, device=args.device, progress=True,
    )
    s = d["splits"]
    print(f"added set {d['name']!r}: {d['count']} objects (train {s.get('train', 0)}, val {s.get('val', 0)}, "
          f"test {s.get('test', 0)}) in {len(d['families'])} families from {d['source']}")
    for file, msg in d.get("failed", {}).items():
        print(f"skipped {file}: {msg}", file=sys.stderr)
    return 0


def _build(args) -> int:
    from ..objects import build_objects, object_sources

    sources = object_sources(args.name, args.split)
    report = build_objects(sources, workers=args.workers, device=args.device, progress=True, use_cache=not args.rebuild,
                           desc=f"{args.name}/{args.split}")
    print(f"{args.name}/{args.split}: {len(sources)} objects, {report.cached} from the cache, {report.built} built, "
          f"{len(report.failures)} failed, {report.seconds:.1f} s")
    for name, msg in report.failures.items():
        print(f"failed: {name}: {msg}", file=sys.stderr)
    return 1 if report.failures else 0


def _remove(args) -> int:
    from ..objects import remove_object_set

    remove_object_set(args.name)
    print(f"removed set {args.name!r} (its cached objects stay in the cache folder)")
    return 0


def register(sub) -> None:
    p = sub.add_parser("objects", help="object sets: list, show (with a contact-sheet PNG), add a folder of meshes, build")
    p.set_defaults(func=lambda args: p.print_help() or 0)
    ops = p.add_subparsers(dest="objects_command", metavar="ACTION")

    q = ops.add_parser("list", help="every set with its counts, splits, sizes and cache state (processes nothing)")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_list)

    q = ops.add_parser("show", help="describe one set; --png draws a contact sheet")
    q.add_argument("name", help="set name (procedural, or one added with `objects add`)")
    q.add_argument("--split", default="all", choices=("train", "val", "test", "all"), help="split")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.add_argument("--png", metavar="FILE", help="write a contact sheet of the split's objects (builds them if needed)")
    q.add_argument("--limit", type=nonnegative_int, default=60,
                   help="objects on the sheet, round-robin over families (0: all)")
    q.add_argument("--family", action="append", help="only this family (repeatable; default: every family)")
    q.add_argument("--style", default="surface", choices=("surface", "hulls"), help="colour by family or by convex part")
    q.add_argument("--workers", type=positive_int, help="build processes (default: one per CPU core)")
    q.set_defaults(func=_show)

    q = ops.add_parser(
        "add", help="turn a folder of meshes (obj, stl, ply, glb, gltf, off) into a named set",
        description="Process every mesh file of a folder (searched recursively; first-level subfolders become "
                    "families) into the object cache and register the set with fixed splits. Convex meshes become "
                    "one convex part directly; the others are decomposed by CoACD (seconds to minutes per file).",
    )
    q.add_argument("name", help="new set name")
    q.add_argument("folder", help="folder of mesh files, searched recursively; first-level subfolders become families")
    q.add_argument("--scale", type=positive_float,
                   help="factor from file units to metres, e.g. 0.001 for millimetres (default: the files are in metres)")
    q.add_argument("--up", default="auto", choices=("auto", "+z", "-z", "+y", "-y", "+x", "-x", "stable"),
                   help="file axis that points up (auto: +y for glTF, +z otherwise; stable: most likely resting pose)")
    q.add_argument("--threshold", type=positive_float, default=0.05,
                   help="CoACD concavity threshold, a fraction of the object's size (smaller: more, tighter parts)")
    q.add_argument("--convex-tolerance", type=nonnegative_float, default=0.01,
                   help="a closed mesh whose convex hull's volume exceeds its own by at most this fraction is taken as "
                        "convex: one part, no CoACD")
    q.add_argument("--max-hulls", type=positive_int, default=32, help="most convex parts per object")
    q.add_argument("--max-hull-vertices", type=positive_int, default=72, help="most vertices per convex part (at least 4)")
    q.add_argument("--val", type=nonnegative_float, default=0.1, help="validation share of each family (0 to 1)")
    q.add_argument("--test", type=nonnegative_float, default=0.1, help="test share of each family (0 to 1)")
    q.add_argument("--seed", type=int, default=0, help="seed of the split")
    q.add_argument("--workers", type=positive_int, help="build processes (default: one per CPU core)")
    add_device_argument(q, "device of the shape-code kernel")
    q.add_argument("--force", action="store_true", help="replace a set of the same name")
    q.set_defaults(func=_add, check=_check_add)

    q = ops.add_parser("build", help="process a set's objects into the cache now (otherwise done on first use)")
    q.add_argument("name", help="set name")
    q.add_argument("--split", default="all", choices=("train", "val", "test", "all"), help="split")
    q.add_argument("--workers", type=positive_int, help="build processes (default: one per CPU core)")
    add_device_argument(q, "device of the shape-code kernel")
    q.add_argument("--rebuild", action="store_true", help="process again even where cached")
    q.set_defaults(func=_build)

    q = ops.add_parser("remove", help="forget a user set")
    q.add_argument("name", help="set name")
    q.set_defaults(func=_remove)

    from ._pregrasp import register_pregrasp

    register_pregrasp(ops)
