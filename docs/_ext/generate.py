"""The docs' generated pages, written into docs/_generated/ (git-ignored) before Sphinx reads
the sources: the namelist reference from the code's own metadata (the output of
``python -m pysph_iad keys``, so no internal module is imported here), autodoc pages for
every public module of the package (found by walking it, so a module that moves keeps its
place; one page per top-level module or subpackage, its submodules on it), and one page per
Fortran source file with its header and its routines (labels
``f90-<routine>``, which the method page links to).

    python docs/_ext/generate.py namelist     # print the namelist page's generated part
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent


def keys_markdown(python: str = sys.executable) -> str:
    """``python -m pysph_iad keys``: every namelist key, as markdown."""
    out = subprocess.run([python, "-m", "pysph_iad", "keys"], cwd=ROOT, check=True,
                         capture_output=True, text=True)
    return out.stdout


def namelist_markdown(python: str = sys.executable) -> str:
    """The ``keys`` output with its headings moved so that its top level is ``##`` (the page
    that includes it has the ``#`` title); nothing else is changed."""
    text = keys_markdown(python)
    levels = [len(m.group(1)) for m in re.finditer(r"^(#+) ", text, re.M)]
    by = min(levels) - 2 if levels else 0
    return re.sub(r"^(#+) ", lambda m: "#" * (len(m.group(1)) - by) + " ", text, flags=re.M)


def public_modules() -> list[str]:
    """Every importable module of pysph_iad but the compiled extension, ``__main__`` and
    private (underscore) modules, in walking order."""
    import pkgutil
    import pysph_iad
    names = ["pysph_iad"]
    for info in pkgutil.walk_packages(pysph_iad.__path__, "pysph_iad."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        names.append(info.name)
    return names


#: implementations whose objects :mod:`pysph_iad.lib` re-exports: documented (and indexed) on
#: the face's page; their own page lists them without index entries (no duplicate targets)
DOCUMENTED_BY_FACE = {"pysph_iad.timestepping.arrays"}


def write_api(out: Path) -> None:
    """One page per top-level module or subpackage of pysph_iad (its submodules on the same
    page, in walking order), and one for the package itself."""
    out.mkdir(parents=True)
    pages: dict[str, list[str]] = {}
    for name in public_modules():
        top = ".".join(name.split(".")[:2])
        pages.setdefault(top, []).append(name)
    for top, names in pages.items():
        title = f"``{top}``"
        text = [title, "=" * len(title), ""]
        for k, name in enumerate(names):
            if k:
                sub = f"``{name}``"
                text += [sub, "-" * len(sub), ""]
            text += [f".. automodule:: {name}", "   :members:", "   :show-inheritance:"]
            if name in DOCUMENTED_BY_FACE:
                text.append("   :no-index:")
            text.append("")
        (out / f"{top}.rst").write_text("\n".join(text))


ROUTINE = re.compile(r"^\s*(?:(?:pure|elemental|recursive|impure|module)\s+)*"
                     r"(?:(?:real|integer|logical)(?:\([^)]*\))?\s+)?(subroutine|function)\s+(\w+)", re.I)


def _header(lines: list[str]) -> list[str]:
    head = []
    for ln in lines:
        if not ln.startswith("!"):
            break
        head.append(ln[1:].removeprefix(" "))
    return head


def _routines(lines: list[str]) -> list[tuple[str, str, list[str], list[str]]]:
    """(kind, name, signature lines, comment lines) for each routine defined in a file."""
    found = []
    for i, ln in enumerate(lines):
        m = ROUTINE.match(ln)
        if not m or ln.strip().lower().startswith("end"):
            continue
        sig = [ln.rstrip()]
        j = i
        while sig[-1].rstrip().endswith("&") and j + 1 < len(lines):
            j += 1
            sig.append(lines[j].rstrip())
        doc, k = [], i - 1
        while k >= 0 and lines[k].strip().startswith("!") and not lines[k].strip().startswith("!$"):
            doc.insert(0, re.sub(r"^\s*!>?\s?", "", lines[k]))
            k -= 1
        if not doc:
            k = j + 1
            while k < len(lines) and lines[k].strip().startswith("!") and not lines[k].strip().startswith("!$"):
                doc.append(re.sub(r"^\s*!>?\s?", "", lines[k]))
                k += 1
        found.append((m.group(1).lower(), m.group(2), sig, doc))
    return found


def _dedent(sig: list[str]) -> str:
    pad = min(len(s) - len(s.lstrip()) for s in sig if s.strip())
    return "\n".join(s[pad:] for s in sig)


def write_fortran(out: Path, src: Path) -> list[str]:
    out.mkdir(parents=True)
    # the modules (.f90) and the fragments they include (.inc: one pair's operator, inlined)
    files = sorted([*src.rglob("*.f90"), *src.rglob("*.inc")],
                   key=lambda p: (p.name.startswith("api"), str(p)))
    labelled: set[str] = set()
    stems = []
    for path in files:
        lines = path.read_text().splitlines()
        rel = path.relative_to(ROOT).as_posix()
        mod = next((m.group(1) for ln in lines if (m := re.match(r"^\s*module\s+(\w+)\s*$", ln, re.I))), None)
        stem = path.relative_to(src).with_suffix("").as_posix().replace("/", "-")
        if path.suffix == ".inc":
            stem += "-inc"
        stems.append(stem)
        page = [f"(f90-file-{stem})=", f"# `{rel}`", ""]
        page += [f"Module `{mod}`." if mod else
                 "No module: " + ("subroutines f2py wraps (the Python boundary)." if path.name.startswith("api")
                                  else "a file `include`d into the modules that use it."), ""]
        head = _header(lines)
        if head:
            page += ["```text", *head, "```", ""]
        routines = _routines(lines)
        if routines:
            page += ["## Routines", ""]
        for kind, name, sig, doc in routines:
            key = name.lower()
            if key not in labelled:
                labelled.add(key)
                page.append(f"(f90-{key})=")
            page += [f"(f90-{stem}-{key})=", f"### {kind} `{name}`", "", "```fortran", _dedent(sig), "```", ""]
            if doc:
                page += ["```text", *doc, "```", ""]
        (out / f"{stem}.md").write_text("\n".join(page).rstrip() + "\n")
    return stems


def generate(docs: Path = DOCS, python: str = sys.executable) -> None:
    gen = docs / "_generated"
    if gen.exists():
        shutil.rmtree(gen)
    gen.mkdir()
    (gen / "namelist_keys.md").write_text(namelist_markdown(python))
    write_api(gen / "api")
    write_fortran(gen / "fortran", ROOT / "fortran")


if __name__ == "__main__":
    if sys.argv[1:] == ["namelist"]:
        sys.stdout.write(namelist_markdown())
    else:
        sys.exit(__doc__)
