"""The argument parser of every omnigrasp command: one-line errors, every default in the help, checked numbers."""

from __future__ import annotations

import argparse
import re


class CliError(Exception):
    """A bad input found before any work started; ``main`` prints it as one line and exits with status 2."""


class HelpFormatter(argparse.HelpFormatter):
    """Help that shows every option's default as "(default: X)", unless its text already names the default,
    the option is a flag (``store_true``), or its default is None (then the text says what happens)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default in (None, argparse.SUPPRESS) or action.nargs == 0 or re.search(r"\bdefault\b", text):
            return text
        if action.option_strings or action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE):
            return f"{text} (default: %(default)s)"
        return text


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line (``PROG: error: MESSAGE (see PROG --help)``, exit
    status 2) instead of the usage text, with :class:`HelpFormatter` for every (sub)command."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self.set_defaults(cli_prog=self.prog)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(text: str, kind: type, what: str):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None


def positive_int(text: str) -> int:
    """argparse type: a whole number of at least 1."""
    value = _number(text, int, "a whole number of at least 1")
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def nonnegative_int(text: str) -> int:
    """argparse type: a whole number of at least 0."""
    value = _number(text, int, "a whole number of at least 0")
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {value}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number above 0."""
    value = _number(text, float, "a number above 0")
    if not 0.0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number above 0, got {text}")
    return value


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number of at least 0."""
    value = _number(text, float, "a number of at least 0")
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number of at least 0, got {text}")
    return value


def unit_interval(text: str) -> float:
    """argparse type: a number in [0, 1] (a share)."""
    value = _number(text, float, "a number in [0, 1]")
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text}")
    return value


DEVICE_HELP = '"auto" (CUDA when torch sees a GPU, else the CPU), "cpu", "cuda" or "cuda:N"'
"""What ``--device`` accepts, for help texts."""

_DEVICE = re.compile(r"^(auto|cpu|cuda(:\d+)?)$")


def device_name(text: str) -> str:
    """argparse type: a ``--device`` value by its form (whether that device exists is checked by
    :func:`omnigrasp.cli._device.resolve_device`, after parsing)."""
    value = text.strip().lower()
    if not _DEVICE.match(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a device; use auto, cpu, cuda or cuda:N (e.g. cuda:0)")
    return value


def add_device_argument(parser: argparse.ArgumentParser, what: str, *, used_when=None, load=None) -> None:
    """Add ``--device`` (default "auto") to ``parser``; ``what`` says what runs on it. ``used_when(args)`` tells
    whether a run uses the device at all (None: always); ``main`` resolves and reports it only then.
    ``load(args)`` -> (worlds, world × policy steps or None, the options of a quick run): ``main`` notes how slow
    that is on the CPU (:func:`omnigrasp.cli._device.cpu_load_note`)."""
    parser.add_argument("--device", type=device_name, default="auto", help=f"{what}: {DEVICE_HELP}")
    parser.set_defaults(device_used_when=used_when, device_load=load)


GENERATORS = ("paper", "ref-impl", "appendix")
"""Names of ``omnigrasp.rl.grasp.TRAJECTORY_GENERATORS`` (kept here so that ``--help`` imports no simulator)."""


def add_generator_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--generator`` and ``--pace``: which random reference trajectories ``--protocol generated`` draws."""
    parser.add_argument("--generator", choices=GENERATORS, default="paper",
                        help="random trajectories of --protocol generated: paper (its text: each path segment's speed "
                             "drawn afresh up to 2 m/s, heights 0.03-1.8 m), ref-impl (the authors' code: the speed a "
                             "random walk of at most 0.5 m/s², heights 0.3-1.8 m) or appendix (heights 0.1-2.0 m)")
    parser.add_argument("--pace", type=positive_float, default=1.0,
                        help="traverse the generated paths this many times as fast (0.25: the same paths at a quarter "
                             "of the speed, the initial raise over 1 s instead of 0.25 s)")


def generator_cfg(args: argparse.Namespace):
    """The ``TrajectoryCfg`` of ``--generator`` and ``--pace``."""
    from ..rl.grasp import generator_trajectory_cfg

    return generator_trajectory_cfg(args.generator, args.pace)
