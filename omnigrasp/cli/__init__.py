"""The ``omnigrasp`` command: one entry point, a subcommand per job (each with ``--help``).

Every subcommand's inputs are checked before work starts (its parser's types, then its ``check(args)``, set
with ``set_defaults(check=...)``): a bad value or file ends the command with one line (``omnigrasp CMD: error:
...``) and exit status 2. ``--device auto`` (the default everywhere) takes CUDA when present and the CPU
otherwise, and says which it took once the inputs passed.
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import threading

from ._parser import CliError, Parser, positive_int

__all__ = ["CliError", "build_parser", "main", "positive_int"]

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


def build_parser() -> Parser:
    """The parser of ``omnigrasp`` and all its subcommands."""
    from .. import __version__

    parser = Parser(
        prog="omnigrasp",
        description="Dexterous SMPL-X humanoids that grasp objects and carry them along trajectories.",
    )
    parser.add_argument("--version", action="version", version=f"omnigrasp {__version__}")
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


def _input_errors() -> tuple[type[Exception], ...]:
    """Errors about the user's input that end a command in one line (imported only when one was raised)."""
    from ..objects import MeshError, ObjectSetError

    return CliError, MeshError, ObjectSetError


def _resolve_device(args) -> str | None:
    """Replace ``args.device`` (auto, cpu, cuda, cuda:N) by the device to run on; returns the one-line note that
    says which (None where the command has no device or does not use it this time)."""
    used_when = getattr(args, "device_used_when", None)
    if getattr(args, "device", None) is None or (used_when is not None and not used_when(args)):
        return None
    from ._device import resolve_device

    args.device, note = resolve_device(args.device)
    return note


def _note_cpu_load(args) -> None:
    """On the CPU, say how slow the command's worlds will be and what a quick run looks like (stderr)."""
    load = getattr(args, "device_load", None)
    if args.device != "cpu" or load is None:
        return
    from ._device import cpu_load_note

    note = cpu_load_note(*load(args))
    if note is not None:
        print(note, file=sys.stderr)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM (``kill``, ``timeout``, a batch scheduler) ends a command as Ctrl-C does: KeyboardInterrupt, so that its
    clean-up runs (a run folder without a checkpoint is removed) and the exit status is 130."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    """Run ``omnigrasp`` with ``argv`` (default: ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version, or a one-line parse error (status 2)
        return exit_.code if isinstance(exit_.code, int) else 0 if exit_.code is None else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from ..warp_setup import quiet_warp
    from ._warnings import one_line_warnings

    quiet_warp()
    with one_line_warnings(), _terminate_as_interrupt():
        try:
            note = _resolve_device(args)
            check = getattr(args, "check", None)
            if check is not None:  # the command's inputs, before any work (CliError: one line, status 2)
                check(args)
            if note is not None:
                print(f"device: {note}", file=sys.stderr)
                _note_cpu_load(args)
            return int(args.func(args) or 0)
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            return 130
        except Exception as err:
            if not isinstance(err, _input_errors()):
                raise
            print(f"{args.cli_prog}: error: {err}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    sys.exit(main())
