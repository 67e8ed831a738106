"""Check the package's import contracts (pyproject.toml [tool.importlinter]) with import-linter.

    .venv/bin/python scripts/lint_imports.py

``lint-imports`` alone cannot read an editable install of meson-python (its finder presents the
package at a virtual path, where import-linter finds no files), so this runs it on the source
tree: the editable finder taken off ``sys.meta_path`` and the repository put first on
``sys.path``. Nothing is imported: import-linter reads the files.
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    sys.meta_path[:] = [f for f in sys.meta_path if type(f).__name__ != "MesonpyMetaFinder"]
    sys.path.insert(0, str(ROOT))
    from importlinter.cli import lint_imports_command
    sys.argv = ["lint-imports", str(ROOT / "pyproject.toml"), "--no-cache", *sys.argv[1:]]
    sys.exit(lint_imports_command())
