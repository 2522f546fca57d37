"""What a notebook needs to show the workflow's artefacts: their paths, never their making.

Snakemake is the only orchestrator: the notebook rules (workflow/rules/*.smk) pass the
config file and the results folder in environment variables, and a notebook that finds an
artefact missing stops with a message naming the snakemake target that builds it.

``PFNAV_CONFIG``
    the config file (default: pfnav's own, :data:`pfnav.workflow.scenario.DEFAULT_CONFIG`, which the
    checkout's ``config/config.yaml`` links to); the workflow passes the merged config it
    ran with (``results/config.yaml``), so ``--configfile`` runs show what they computed.
``PFNAV_RESULTS``
    the workflow's ``results/`` folder (default: that of :func:`workflow_folder`).
"""

from __future__ import annotations

import os
from pathlib import Path

from pfnav.errors import InputError
from pfnav.workflow.scenario import DEFAULT_CONFIG, load_config

ENV_CONFIG = "PFNAV_CONFIG"
ENV_RESULTS = "PFNAV_RESULTS"


class MissingArtefactError(InputError):
    """A notebook's input is not there: build it with the snakemake target named."""


def config_path() -> Path:
    return Path(os.environ.get(ENV_CONFIG, str(DEFAULT_CONFIG)))


def results_root() -> Path:
    env = os.environ.get(ENV_RESULTS)
    return Path(env) if env else workflow_folder() / "results"


def workflow_folder(start: Path | None = None) -> Path:
    """The nearest folder from ``start`` (default: the current one) upward that holds a
    ``Snakefile``, where snakemake runs and writes ``results/`` (a notebook opened in a
    checkout's ``notebooks/`` finds the checkout); ``start`` itself when none does."""
    start = Path.cwd() if start is None else Path(start)
    for folder in (start, *start.parents):
        if (folder / "Snakefile").is_file():
            return folder
    return start


def experiment_config(experiment: str) -> dict:
    """One experiment's section of the config the workflow ran with."""
    return load_config(config_path(), experiment)


def require(*paths) -> list[Path]:
    """``paths`` (relative to the results folder, or absolute) as paths; raise
    :class:`MissingArtefactError` naming the snakemake targets of the missing ones."""
    root = results_root()
    out = [p if Path(p).is_absolute() else root / p for p in map(Path, paths)]
    missing = [p for p in out if not p.exists()]
    if missing:
        targets = " ".join(_target(p, root) for p in missing)
        raise MissingArtefactError(
            f"{len(missing)} artefact(s) missing under {root}: {', '.join(map(str, missing))}; "
            f"expected the workflow's outputs. Build them with: snakemake --cores 2 {targets}"
        )
    return out


def _target(path: Path, root: Path) -> str:
    """The snakemake target of ``path`` (workflow paths are relative to the folder holding
    ``results/``)."""
    for base, prefix in ((root, Path("results")), (root.parent, Path("."))):
        try:
            return str(prefix / path.relative_to(base))
        except ValueError:
            continue
    return str(path)
