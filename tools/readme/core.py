"""The block mechanism: a registry of renderers, the pages that hold their blocks, rendering.

A page (README.md, docs/*.md, docs/results/*.md) holds generated blocks between
``<!-- table:NAME -->`` and ``<!-- /table:NAME -->``; NAME is a key of :data:`TABLES`
(``@table("NAME")`` registers a function of the figures folder returning markdown, and
:func:`include` one that copies a ``figures/*.md`` an experiment writes). Every renderer
has exactly one block over all pages.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import pandas as pd

__all__ = ["BLOCK", "FIGURES", "README", "ROOT", "TABLES", "RenderError", "pages", "pct_above"]
__all__ += ["render", "render_pages"]

ROOT = Path(__file__).resolve().parent.parent.parent
README = ROOT / "README.md"
FIGURES = ROOT / "figures"
#: benchmark records (not workflow artefacts): the default workflow's own duration
WORKFLOW_RUN = ROOT / "docs" / "workflow_run.json"

#: block name -> renderer(figures folder) -> markdown
TABLES: dict[str, Callable[[Path], str]] = {}

BLOCK = re.compile(
    r"(<!-- table:(?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)(<!-- /table:(?P=name) -->)", re.S
)


class RenderError(Exception):
    """A marker without a renderer, a renderer without its marker, or a missing artefact."""


def table(name: str):
    def register(fn):
        TABLES[name] = fn
        return fn

    return register


def missing(path: Path) -> RenderError:
    try:
        target = path.relative_to(path.parent.parent)
    except ValueError:
        target = path.name
    return RenderError(f"{path} is missing; build it with `snakemake --cores 2 {target}`")


def read_csv(figures: Path, name: str) -> pd.DataFrame:
    path = figures / name
    if not path.exists():
        raise missing(path)
    return pd.read_csv(path)


def read_text(figures: Path, name: str) -> str:
    path = figures / name
    if not path.exists():
        raise missing(path)
    return path.read_text()


def include(name: str, filename: str, levels: int = 2) -> None:
    """Register ``name`` as the content of ``figures/filename`` (an experiment's own
    markdown table), its headings moved ``levels`` down to sit inside a page's section."""

    def render(figures: Path) -> str:
        body = read_text(figures, filename).strip("\n")
        body = re.sub(
            r"^(#+) ", lambda m: "#" * min(6, len(m.group(1)) + levels) + " ", body, flags=re.M
        )
        return f"From `figures/{filename}` (written by the workflow):\n\n{body}\n"

    TABLES[name] = render


def fmt(x, spec: str = ".3f", missing: str = "-") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return missing
    return format(x, spec)


def pct_above(x: float, ref: float) -> str:
    """``x`` relative to ``ref`` as a signed whole percentage, e.g. ``+42 %``."""
    return f"{100 * (x / ref - 1):+.0f} %"


def bullets(lines: list[str]) -> str:
    return "\n" + "\n".join(f"- {line}" for line in lines) + "\n"


def pages(root: Path = ROOT) -> list[Path]:
    """Every page that may hold blocks: the README and every markdown file under docs/."""
    return [root / "README.md"] + sorted((root / "docs").rglob("*.md"))


def render(text: str, figures: Path = FIGURES) -> str:
    """``text`` with every block replaced by its renderer's output."""
    found = [m.group("name") for m in BLOCK.finditer(text)]
    unknown = sorted(set(found) - set(TABLES))
    if unknown:
        raise RenderError(
            f"markers {unknown} have no renderer; expected names among {sorted(TABLES)}"
        )
    return BLOCK.sub(lambda m: m.group(1) + TABLES[m.group("name")](figures) + m.group(4), text)


def render_pages(texts: dict[str, str], figures: Path = FIGURES) -> dict[str, str]:
    """Every page rendered; each renderer's block must appear exactly once over all pages."""
    found = [(m.group("name"), page) for page, t in texts.items() for m in BLOCK.finditer(t)]
    names = [n for n, _ in found]
    absent = sorted(set(TABLES) - set(names))
    if absent:
        raise RenderError(f"renderers {absent} have no `<!-- table:NAME -->` block in any page")
    dup = sorted(
        {f"{n} ({', '.join(p for m, p in found if m == n)})" for n in names if names.count(n) > 1}
    )
    if dup:
        raise RenderError(f"blocks {dup} appear more than once; expected each once")
    return {page: render(t, figures) for page, t in texts.items()}
