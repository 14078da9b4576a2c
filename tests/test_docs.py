"""The documentation stays accurate: README lists every command, links resolve, cited raw files exist, and the
figures table of benchmarks/README.md is what the results files hold."""

import argparse
import re
from pathlib import Path

import pytest

from benchmarks.figures import README, generated_section, readme_section, value
from omnigrasp.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]


def _commands(parser: argparse.ArgumentParser, prefix: str = "") -> list[str]:
    """Every leaf subcommand path of the parser, e.g. "objects list", "train grasp", "demo"."""
    subparsers = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subparsers:
        return [prefix.strip()]
    return [c for a in subparsers for name, sub in a.choices.items() for c in _commands(sub, f"{prefix} {name}")]


def test_readme_lists_every_command_and_fits_180_lines():
    readme = (ROOT / "README.md").read_text()
    commands = _commands(build_parser())
    assert "train grasp" in commands and "objects pregrasp" in commands  # the walk found the nested ones
    missing = [c for c in commands if f"| `omnigrasp {c}" not in readme]
    assert not missing, f"README's command table lacks {missing}: add a row for each"
    assert len(readme.splitlines()) <= 180


def test_readme_and_docs_links_resolve():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), *(ROOT / "benchmarks").glob("*.md")]
    for page in pages:
        for target in re.findall(r"\]\(([^)#]+)\)", page.read_text()):
            if target.startswith("http"):
                continue
            if target == "docs/images/lift.png":  # the picture is added separately
                continue
            assert (page.parent / target).exists(), f"{page.relative_to(ROOT)} links to {target}, which does not exist"


def test_every_raw_file_results_cites_exists():
    text = (ROOT / "benchmarks" / "RESULTS.md").read_text()
    paths = set(re.findall(r"benchmarks/results/[\w./-]+", text))
    assert paths
    missing = sorted(p for p in paths if not (ROOT / p.rstrip(".")).exists())
    assert not missing, f"RESULTS.md cites {missing}, which are not in the tree"


def test_benchmarks_readme_figures_match_the_results_files():
    assert readme_section(README.read_text()) == generated_section(), (
        "benchmarks/README.md's figures table differs from benchmarks/figures.json and the results files: run "
        "python -m benchmarks.figures --write")


def test_a_figure_whose_record_is_missing_fails_with_its_name():
    row = {"figure": "made up", "source": {"file": "h100_2026-12-23/env.jsonl", "where": {"num_envs": 3}}, "format": ""}
    with pytest.raises(ValueError, match="made up"):
        value(row)


def test_the_readme_python_api_runs(tmp_path, monkeypatch):
    """README's "Python API" block runs as written (from any folder): a scene step, an env step, two PPO iterations
    and the shipped policy acting in that env."""
    monkeypatch.chdir(tmp_path)  # train_grasp's default run folder is runs/grasp/<date_time> under the working folder
    code = re.search(r"## Python API\n\n```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    names: dict = {}
    exec(compile(code, "README.md (Python API)", "exec"), names)
    env = names["env"]
    actions = names["policy"](env.get_observations())
    assert actions.shape == (env.num_envs, env.num_actions) and bool(actions.isfinite().all())
