"""Write a thin notebook from a list of cells.

Cells are ``("md", text)``, ``("code", source)`` or ``("check", source, expected_stdout)``.
Outputs are not committed (the workflow's executed copies live in results/notebooks/),
except the expected output of ``check`` cells: nbval (``--nbval-lax``) compares a cell
marked ``# NBVAL_CHECK_OUTPUT`` against its *stored* output, so that output must be there.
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
    nb.cells = []
    for kind, src, *expected in cells:
        if kind == "md":
            nb.cells.append(nbformat.v4.new_markdown_cell(src))
        elif kind == "code":
            nb.cells.append(nbformat.v4.new_code_cell(src))
        elif kind == "check":
            cell = nbformat.v4.new_code_cell("# NBVAL_CHECK_OUTPUT\n" + src)
            cell.execution_count = 1
            cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=expected[0])]
            nb.cells.append(cell)
        else:
            raise ValueError(f"cell kind {kind!r}; expected 'md', 'code' or 'check'")
    nbformat.write(nb, Path(path))


if __name__ == "__main__":
    sys.exit("import write_notebook from this module")
