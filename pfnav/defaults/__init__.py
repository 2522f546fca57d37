"""The files pfnav ships as package data, found with :mod:`importlib.resources` so that an
installed pfnav (a wheel in site-packages, no checkout) reads the same files as a checkout.

``config.yaml``
    every parameter of every experiment: the default of :func:`pfnav.workflow.scenario.load_config`
    and the workflow's config (the checkout's ``config/config.yaml`` is a symlink to it,
    which the Snakefile reads; override it with ``--configfile`` / ``--config``).
``schemas/``
    its JSON schema, one ``*.schema.yaml`` per kind of section, applied by
    :mod:`pfnav.workflow.config_schema` (the checkout's ``workflow/schemas`` is a symlink to it).

Every reader of these files in pfnav takes its path from :func:`package_file`.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from pfnav.errors import InputError


def package_file(name: str) -> Path:
    """The path of the shipped file or folder ``name`` (``"config.yaml"``, ``"schemas"``)."""
    ref = files(__name__) / name
    if not isinstance(ref, Path):
        raise InputError(
            f"pfnav's package data {name!r} is not on the file system ({ref!r}); expected pfnav "
            "installed as a folder (pip install, not a zip import)"
        )
    if not ref.exists():
        raise InputError(f"pfnav's package data {str(ref)!r} is missing; reinstall pfnav")
    return ref
