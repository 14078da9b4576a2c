"""The ``omnigrasp`` command: one entry point, a subcommand per job (each with ``--help``)."""

from __future__ import annotations

import argparse
import importlib
import sys

# subcommand name -> module under omnigrasp.cli that defines register(subparsers)
_COMMANDS = {
    "demo": "_demo",
    "info": "_info",
    "objects": "_objects",
    "train": "_train",
    "play": "_play",
    "eval": "_eval",
    "export-usd": "_export",
    "bench": "_bench",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="omnigrasp",
        description="Dexterous SMPL-X humanoids that grasp objects and carry them along trajectories.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _COMMANDS.values():
        try:
            mod = importlib.import_module(f"omnigrasp.cli.{module}")
        except ModuleNotFoundError as err:
            if err.name != f"omnigrasp.cli.{module}":
                raise
            continue
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .._warp import quiet_warp

    quiet_warp()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
