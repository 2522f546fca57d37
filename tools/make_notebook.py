"""Build the thin notebooks ``notebooks/NN_name.ipynb`` from their committed sources
``notebooks/src/NN_name.py``.

A source is a Python file of cells (after an optional header of comments, e.g. the
``# ruff: noqa: B018`` that lets a cell end in an expression to display), each opened by a
marker line::

    # %% [markdown]      a markdown cell; its lines are written as comments ("# text")
    # %%                 a code cell
    # %% [check]         a code cell that nbval compares with its expected output ...
    # %% [expected]      ... written here as comments, right after the check cell

Outputs are not committed (the workflow's executed copies live in results/notebooks/),
except the expected output of ``check`` cells: nbval (``--nbval-lax``) compares a cell
marked ``# NBVAL_CHECK_OUTPUT`` with its *stored* output, so that output must be there.

    python tools/make_notebook.py            # rebuild every notebook from notebooks/src/
    python tools/make_notebook.py --check    # exit 1 if a committed notebook differs
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ROOT / "notebooks" / "src"
NOTEBOOKS = ROOT / "notebooks"
MARKER = re.compile(r"^# %%(?: \[(markdown|check|expected)\])?\s*$")


def parse_source(text: str) -> list[tuple]:
    """Cells ``("md", text)``, ``("code", source)``, ``("check", source, expected)``."""
    cells: list[list] = []
    for line in text.splitlines():
        m = MARKER.match(line)
        if m:
            cells.append([m.group(1) or "code", []])
        elif cells:
            cells[-1][1].append(line)
        elif line.strip() and not line.startswith("#"):  # a comment header is not a cell
            raise ValueError(f"text before the first cell marker: {line!r}")
    out = []
    for kind, lines in cells:
        while lines and not lines[-1].strip():
            lines.pop()
        if kind in ("markdown", "expected"):
            body = "\n".join(re.sub(r"^# ?", "", ln) for ln in lines)
        else:
            body = "\n".join(lines)
        if kind == "markdown":
            out.append(("md", body))
        elif kind == "code":
            out.append(("code", body))
        elif kind == "check":
            out.append(("check", body, None))
        else:
            if not out or out[-1][0] != "check":
                raise ValueError("an [expected] cell must follow a [check] cell")
            out[-1] = ("check", out[-1][1], body + "\n")
    for cell in out:
        if cell[0] == "check" and cell[2] is None:
            raise ValueError(f"check cell without an [expected] cell: {cell[1][:60]!r}")
    return out


def build_notebook(cells) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "display_name": "Python 3",
        "language": "python",
        "name": "python3",
    }
    for i, (kind, src, *expected) in enumerate(cells):
        if kind == "md":
            cell = nbformat.v4.new_markdown_cell(src)
        elif kind == "code":
            cell = nbformat.v4.new_code_cell(src)
        elif kind == "check":
            cell = nbformat.v4.new_code_cell("# NBVAL_CHECK_OUTPUT\n" + src)
            cell.execution_count = 1
            cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=expected[0])]
        else:
            raise ValueError(f"cell kind {kind!r}; expected 'md', 'code' or 'check'")
        cell["id"] = f"cell-{i:02d}"  # stable ids: a rebuild is byte-identical
        nb.cells.append(cell)
    return nb


def write_notebook(path, cells) -> None:
    nbformat.write(build_notebook(cells), Path(path))


def notebook_text(source: Path) -> str:
    return nbformat.writes(build_notebook(parse_source(source.read_text()))) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a notebook would change")
    args = ap.parse_args(argv)
    stale = []
    for src in sorted(SOURCES.glob("*.py")):
        target = NOTEBOOKS / f"{src.stem}.ipynb"
        text = notebook_text(src)
        if args.check:
            if not target.exists() or target.read_text() != text:
                stale.append(target.name)
        else:
            target.write_text(text)
    if stale:
        print(f"make_notebook: {stale} differ from notebooks/src/; run tools/make_notebook.py")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
