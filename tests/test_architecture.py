"""The package's shape (issue 25; docs/architecture.md): the import contracts in pyproject.toml
hold (import-linter), a breach of them fails, no import cycle between moldgen's modules (lazy
imports inside functions included), modules of at most MAX_MODULE_LINES lines, a small root,
and every subpackage says what it owns and what it may import."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "moldgen"
#: issue 25: "No module in moldgen/ is over 450 lines".
MAX_MODULE_LINES = 450
#: issue 25: "The root of moldgen/ holds at most 8 modules".
MAX_ROOT_MODULES = 8

pytest.importorskip("importlinter", reason="import-linter is a test dependency ([test])")


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on pyproject.toml's contracts, for the package found first in ``cwd``."""
    code = ("import sys; from importlinter.cli import lint_imports; "
            "sys.exit(lint_imports(config_filename='pyproject.toml', no_cache=True))")
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(cwd)})


def test_import_contracts_are_kept():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "BROKEN" not in res.stdout
    kept = res.stdout.count(" KEPT")
    assert kept >= 2, res.stdout


def test_a_breach_fails_the_contracts(tmp_path):
    """The contracts can fail: the geometry importing the FE (a lazy import, in a function)."""
    shutil.copytree(PKG, tmp_path / "moldgen", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    kernel = tmp_path / "moldgen" / "geometry" / "kernel.py"
    kernel.write_text(kernel.read_text() + "\n\ndef _breach():\n"
                      "    from moldgen.simulate import run  # noqa: F401\n")
    res = _lint(tmp_path)
    assert res.returncode != 0, res.stdout
    assert "moldgen.geometry.kernel -> moldgen.simulate.run" in res.stdout, res.stdout


def _module_graph() -> dict[str, set[str]]:
    import grimp

    g = grimp.build_graph("moldgen", include_external_packages=False, cache_dir=None)
    return {m: set(g.find_modules_directly_imported_by(m)) for m in g.modules}


def _strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative: the components with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on, stack, out = set(), [], []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph.get(start, ()))))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_tarjan_finds_a_cycle():
    """The cycle finder itself, on a graph with one known cycle and a tail."""
    g = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"a"}}
    assert _strongly_connected(g) == [["a", "b", "c"]]
    assert _strongly_connected({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    cycles = _strongly_connected(_module_graph())
    assert cycles == [], cycles


def test_modules_are_small():
    big = {str(p.relative_to(ROOT)): n for p in PKG.rglob("*.py")
           if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert big == {}, big


def test_root_is_small():
    mods = sorted(p.name for p in PKG.glob("*.py"))
    assert len(mods) <= MAX_ROOT_MODULES, mods


def test_every_subpackage_says_what_it_owns_and_may_import():
    for init in sorted(PKG.glob("*/__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text())) or ""
        assert len(doc) > 80, f"{init.relative_to(ROOT)} has no docstring worth the name"
        assert "import" in doc, f"{init.relative_to(ROOT)}: say what it may import"
