"""The package's architecture, held: the import-linter contracts of pyproject.toml (the layers,
each importing only those below it; ``lib`` imported by nothing of ours), the compiled
extension imported by one module alone, and tests that import only the package and their own
helpers."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pysph_iad"


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in a file, at any depth (``from a import b`` gives a.b
    as well as a, so that ``from pysph_iad import _core`` is seen)."""
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.append((node.lineno, node.module))
            out += [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == \
                "import_module" and node.args and isinstance(node.args[0], ast.Constant):
            out.append((node.lineno, str(node.args[0].value)))
    return out


def test_the_import_contracts_are_kept() -> None:
    pytest.importorskip("importlinter")
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "lint_imports.py")], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "0 broken" in p.stdout, p.stdout[-2000:]


def test_the_contract_names_every_subpackage() -> None:
    """A new subpackage must take its place in the layers (else import-linter checks nothing of it)."""
    import tomllib
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    layers = {m.removeprefix("pysph_iad.") for m in cfg[0]["layers"]}
    subpackages = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert subpackages == layers, (subpackages - layers, layers - subpackages)
    top = {p.stem for p in PACKAGE.glob("*.py")}
    assert top == {"__init__", "__main__", "lib"}, top


def test_the_extension_is_imported_by_one_module() -> None:
    who = sorted(str(p.relative_to(ROOT)) for p in PACKAGE.rglob("*.py")
                 for _, mod in _imports(p) if mod == "pysph_iad._core")
    assert who == ["pysph_iad/core/extension.py"], who


def test_nothing_of_the_package_imports_lib() -> None:
    who = sorted(str(p.relative_to(ROOT)) for p in PACKAGE.rglob("*.py")
                 for _, mod in _imports(p) if mod == "pysph_iad.lib" and p != PACKAGE / "__init__.py")
    assert who == [], who


def test_tests_import_only_the_package_and_their_helpers() -> None:
    """No test loads a file of scripts/ or benchmarks/ (by path or by sys.path): what a test
    checks is product, so it lives in the package."""
    bad = []
    for p in sorted(q for q in (ROOT / "tests").glob("*.py") if q.name != "test_layers.py"):
        text = p.read_text(encoding="utf-8")
        for marker in ("spec_from_file_location", "sys.path.insert", "sys.path.append", "runpy"):
            if marker in text:
                bad.append(f"{p.name}: {marker}")
        for line, mod in _imports(p):
            top = mod.split(".")[0]
            if top in ("scripts", "benchmarks"):
                bad.append(f"{p.name}:{line}: {mod}")
    assert bad == [], bad
