"""The package layout's rules, read from the source: no import cycle between modules or between packages, no import
of another package's private module (``_name.py``), and the layering of the motion prior over rl."""

from __future__ import annotations

import ast
import collections
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "omnigrasp"


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}


def _package(module: str) -> str:
    return module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]


def _imports(path: Path, importer: str | None) -> list[tuple[int, str]]:
    """(line, imported omnigrasp module) of every import in ``path``, function-level ones included; a ``from P import
    name`` counts as an import of the submodule ``P.name`` where there is one."""
    base = _package(importer) if importer else ""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base.split(".")[: len(base.split(".")) - node.level + 1]
                target = ".".join(parts + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [f"{target}.{a.name}" for a in node.names]
            found += [(node.lineno, n if n in MODULES else target) for n in names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
    return [(line, m) for line, m in found if m.split(".")[0] == "omnigrasp" and m in MODULES]


def _edges() -> dict[str, set[str]]:
    edges = collections.defaultdict(set)
    for name, path in MODULES.items():
        edges[name] |= {m for _, m in _imports(path, name) if m != name}
    return edges


def _group(module: str) -> str:
    """The package a module belongs to for the cycle rule: omnigrasp.<pkg>, or omnigrasp.<pkg>.<subpkg>."""
    parts = module.split(".")
    for depth in (3, 2):
        candidate = ".".join(parts[:depth])
        if len(parts) >= depth and candidate in MODULES and MODULES[candidate].name == "__init__.py":
            return candidate
    return ".".join(parts[:2])


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on_stack.discard(component[-1])
            if len(component) > 1:
                out.append(sorted(component))

    for v in list(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_between_modules():
    assert _cycles(_edges()) == []


def test_no_import_cycle_between_packages():
    packages = collections.defaultdict(set)
    for a, targets in _edges().items():
        for b in targets:
            ga, gb = _group(a), _group(b)
            if ga != gb and not ga.startswith(gb + "."):  # a subpackage uses its parent's modules
                packages[ga].add(gb)
    assert _cycles(packages) == []


def _private_module(module: str) -> str | None:
    """The private module (``_name``) ``module`` is or lies in, if any."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if part.startswith("_") and not part.startswith("__"):
            return ".".join(parts[: i + 1])
    return None


def test_no_import_of_another_package_s_private_module():
    """Inside the package a private module is imported only from its own package (or a subpackage of it); tests and
    benchmarks import public names only."""
    bad = []
    sources = [(p, _module_name(p)) for p in PACKAGE.rglob("*.py")]
    sources += [(p, None) for d in ("tests", "benchmarks") for p in (ROOT / d).rglob("*.py")]
    for path, importer in sources:
        for line, module in _imports(path, importer):
            private = _private_module(module)
            if private is None:
                continue
            owner = private.rpartition(".")[0]
            if importer is None or not (_package(importer) + ".").startswith(owner + "."):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    assert bad == []


def test_rl_does_not_import_the_motion_prior():
    """The motion prior builds on rl (its imitation env, PPO); a latent-action grasp env gets its decoder passed in."""
    rl = [m for m in MODULES if m.startswith("omnigrasp.rl")]
    edges = _edges()
    assert [(m, t) for m in rl for t in edges[m] if t.startswith("omnigrasp.motion_prior")] == []
