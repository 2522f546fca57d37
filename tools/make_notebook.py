"""Write a thin notebook from a list of (kind, source) cells: ``python tools/make_notebook.py``.

Notebooks are generated so that their code stays reviewable as text; outputs are not
committed (the workflow's executed copies live in results/notebooks/).
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat


def write_notebook(path, cells) -> None:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "display_name": "Python 3",
        "language": "python",
        "name": "python3",
    }
    nb.cells = [
        nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src)
        for kind, src in cells
    ]
    nbformat.write(nb, Path(path))


if __name__ == "__main__":
    sys.exit("import write_notebook from this module")
