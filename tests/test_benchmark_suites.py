"""The named GPU suites (python -m benchmarks run): one docstring line each, and every command they build names a
benchmark that exists, with options its parser takes (checked on a dry run, which runs nothing)."""

import contextlib
import io
import re
import shlex
from pathlib import Path

from benchmarks.__main__ import SUITES, main

ROOT = Path(__file__).resolve().parents[1]


def _dry_run(*argv: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["run", "--dry-run", *argv]) == 0
    return out.getvalue()


def test_every_suite_has_a_one_line_docstring_and_is_listed():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["list"]) == 0
    lines = out.getvalue().splitlines()
    assert [line.split()[0] for line in lines] == list(SUITES)
    for name, suite in SUITES.items():
        doc = suite.__doc__ or ""
        assert doc and "\n" not in doc.strip(), f"suite {name}: one docstring line, got {doc!r}"


def test_dry_run_of_every_suite_names_existing_benchmarks(tmp_path, monkeypatch):
    monkeypatch.setenv("OUT", str(tmp_path))
    text = _dry_run(*SUITES, "--limits", "10", "--prior", "p.pt", "--resume", "--ppo", "schedule=fixed")
    for name in SUITES:
        assert f"## suite {name} at" in text
    commands = [shlex.split(line[2:]) for line in text.splitlines() if line.startswith("$ ")]
    modules = {c[c.index("-m") + 1] for c in commands if "-m" in c}
    scripts = {c[1] for c in commands if len(c) > 1 and c[1].startswith("benchmarks/")}
    assert modules and scripts
    for module in modules:
        assert (ROOT / (module.replace(".", "/") + ".py")).exists(), module
    for script in scripts:
        assert (ROOT / script).exists(), script
    for command in commands:  # every option a suite passes is one its benchmark's parser defines
        target = command[command.index("-m") + 1] if "-m" in command else command[1] if len(command) > 1 else None
        if not target or not target.startswith("benchmarks"):
            continue
        path = ROOT / (target.replace(".", "/") + ".py" if "-m" in command else target)
        source = path.read_text()
        for option in (a for a in command if a.startswith("--")):
            assert re.search(rf"[\"']{re.escape(option)}[\"'=]", source) or (
                option.startswith("--no-") and f'"--{option[5:]}"' in source), f"{target} takes no {option}"
    assert not list(tmp_path.iterdir())  # a dry run writes nothing


def test_an_unknown_suite_is_refused_with_the_list():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["run", "no-such-suite"]) == 2
    assert "no-such-suite" in err.getvalue() and "physics" in err.getvalue()
