"""Markdown pipe tables: the one writer of every table an experiment writes to ``figures/*.md``
and of the tables ``tools/render_readme.py`` renders into the pages."""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def table_lines(header: Sequence, rows: Iterable[Sequence]) -> list[str]:
    """The lines of a pipe table: the header, the rule ``|---|...|``, one line per row.

    Parameters
    ----------
    header : sequence
        Column titles (``""`` over an index column); each cell is written as ``str(cell)``.
    rows : iterable of sequences
        One sequence of already formatted cells per row, as many as ``header``.

    Returns
    -------
    list of str
        ``2 + len(rows)`` lines without line ends, e.g. ``"| a | b |"``.

    Raises
    ------
    ValueError
        A row with another number of cells than ``header`` (a column would shift).
    """
    header = [str(c) for c in header]
    lines = [_line(header), "|" + "---|" * len(header)]
    for row in rows:
        cells = [str(c) for c in row]
        if len(cells) != len(header):
            raise ValueError(
                f"table row {cells!r} has {len(cells)} cells; expected {len(header)} "
                f"(the header {header!r})"
            )
        lines.append(_line(cells))
    return lines


def markdown_table(header: Sequence, rows: Iterable[Sequence]) -> str:
    """:func:`table_lines` joined, with a final line end (one block of a page or a file)."""
    return "\n".join(table_lines(header, rows)) + "\n"


def _line(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"
