"""The current headline figures as a Markdown table, read from the raw results files that ``figures.json`` names.

    python -m benchmarks.figures            # print the table
    python -m benchmarks.figures --write    # put it into benchmarks/README.md, between the markers
    python -m benchmarks.figures --check    # exit 1 if benchmarks/README.md holds another table

Each row of ``figures.json`` names a results file under ``benchmarks/results/`` (a JSON file, or the one record of a
JSONL file that matches ``where``) and a ``format`` string filled from that record; a row with ``value`` instead is
static text. A file or a record that is missing, or a ``where`` that matches more than one record, is an error that
names the row, so the table cannot quietly show a figure its data does not hold.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIGURES = HERE / "figures.json"
RESULTS = HERE / "results"
README = HERE / "README.md"
BEGIN = "<!-- figures: begin (python -m benchmarks.figures --write; edit benchmarks/figures.json, not this table) -->"
END = "<!-- figures: end -->"
COLUMNS = ("figure", "value", "device", "commit", "command", "date")


def _record(row: dict) -> dict:
    """The record of ``row["source"]``: the JSON file itself, or the JSONL record that matches ``where``."""
    source = row["source"]
    path = RESULTS / source["file"]
    if not path.exists():
        raise ValueError(f"figure {row['figure']!r}: {path} does not exist")
    if path.suffix == ".json":
        return json.loads(path.read_text())
    where = source.get("where", {})
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    found = [r for r in records if all(r.get(k) == v for k, v in where.items())]
    if len(found) != 1:
        raise ValueError(f"figure {row['figure']!r}: {len(found)} records of {path} match {where}, expected one")
    return found[0]


def value(row: dict) -> str:
    """The row's value: its ``format`` filled from its source record, or its static ``value``."""
    if "source" not in row:
        return row["value"]
    return row["format"].format(**_record(row))


def table(figures: list[dict]) -> str:
    """The Markdown table of the figures, one row each."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for row in figures:
        cells = {**row, "value": value(row)}
        cells["command"] = f"`{row['command']}`" if row.get("command") else ""
        lines.append("| " + " | ".join(str(cells.get(c, "")) for c in COLUMNS) + " |")
    return "\n".join(lines)


def generated_section() -> str:
    """The README section between the markers, as the figures file and the results files give it now."""
    figures = json.loads(FIGURES.read_text())["figures"]
    return f"{BEGIN}\n{table(figures)}\n{END}"


def readme_section(text: str) -> str:
    """The section between the markers in ``text``."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"{README} lacks the markers {BEGIN!r} … {END!r}")
    return text[text.index(BEGIN):text.index(END) + len(END)]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.figures", description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group()
    g.add_argument("--write", action="store_true", help="replace the table in benchmarks/README.md")
    g.add_argument("--check", action="store_true", help="exit 1 if benchmarks/README.md holds another table")
    args = p.parse_args(argv)
    section = generated_section()
    if args.write:
        text = README.read_text()
        README.write_text(text.replace(readme_section(text), section))
    elif args.check:
        if readme_section(README.read_text()) != section:
            print(f"{README} is out of date: run python -m benchmarks.figures --write", file=sys.stderr)
            return 1
    else:
        print(section)
    return 0


if __name__ == "__main__":
    sys.exit(main())
