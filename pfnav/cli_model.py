"""Learned models on the command line: ``pfnav fit`` writes one, ``pfnav plan --model``
plans with it and ``pfnav plan --save-model`` writes the model a plan used
(:class:`pfnav.planning.model_file.PlanModel`).

``pfnav fit --extent XMIN XMAX YMIN YMAX --rbf N [--vehicle ...] --model FILE`` learns the
operators for maps of that extent (any map of the same aspect ratio fits: the model lives
in the planning frame) and writes them with their basis and settings to ``FILE`` (``.npz``,
atomically). ``pfnav plan --model FILE ...`` then skips the snapshots and operators stages;
the options that define a model (``--vehicle``, ``--samples-per-rbf``, ``--seed``,
``--operators``, ``--rbf``, ``--headings``) are the model's unless given, and one given that disagrees with
the model is refused (exit status 2), as is a map whose basis is not the model's.
"""

from __future__ import annotations

import time
from pathlib import Path

from pfnav.cli_options import add_settings_options, settings_from_args
from pfnav.errors import InputError

#: the options of ``pfnav fit``: the fields of PlanSettings that define a model
FIT_SETTINGS = ("n_rbf", "samples_per_rbf", "seed", "vehicle", "operators", "n_headings")


def add_fit_parser(sub) -> None:
    """The ``fit`` subcommand on the subparsers ``sub``."""
    from pfnav.planning import PlanSettings

    fit = sub.add_parser(
        "fit",
        help="learn the operators for maps of an extent and write them to a model file",
        description=(
            "Learn the vehicle's operators on the basis of --rbf centres over --extent and "
            "write them, with the basis and the settings they depend on, to --model FILE "
            "(.npz). 'pfnav plan --model FILE' plans with them on any map of that aspect "
            "ratio without learning again. Exit status: 0 written, 2 bad input."
        ),
    )
    fit.add_argument(
        "--extent",
        nargs=4,
        type=float,
        required=True,
        metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
        help="the maps' extent (coordinates of the first and last cell centres). Required.",
    )
    groups = {"task": fit, "vehicle": fit.add_argument_group("vehicle"), "planner": fit}
    add_settings_options(groups, PlanSettings, only=FIT_SETTINGS)
    fit.add_argument(
        "--model", required=True, metavar="FILE", help="the model file to write (.npz). Required."
    )
    fit.add_argument(
        "--quiet", action="store_true", help="no progress lines on stderr (default: off)"
    )


def run_fit(args, log) -> int:
    """``pfnav fit``: learn and write the model; 0 when written."""
    from pfnav.planning import Planner, PlanSettings
    from pfnav.profiling import StageProfile

    settings = settings_from_args(PlanSettings, args)
    settings.check()
    if settings.n_rbf == "auto":
        raise InputError(
            "pfnav fit --rbf auto; expected a number of centres (auto depends on the task)"
        )
    profile = StageProfile()
    t0 = time.perf_counter()
    planner = Planner(settings).fit(tuple(args.extent), profile=profile)
    seconds = time.perf_counter() - t0
    path = planner.save_model(args.model)
    stages = ", ".join(f"{r.name} {r.seconds:.2f} s" for r in profile.records)
    log(f"fit: {planner.model_.describe()} ({stages}; {seconds:.2f} s in all)")
    log(f"wrote {path}")
    return 0


def with_model_settings(settings, args, model):
    """``settings`` with the model's values for the model-defining options not given on the
    command line (``args.given``, :func:`pfnav.cli.given_options`); a given one that
    disagrees, its default value included, is refused by :meth:`PlanModel.check_settings`."""
    import dataclasses

    adopt = {
        name: model.settings[name]
        for name in ("vehicle", "samples_per_rbf", "seed", "n_headings")
        if name not in args.given
    }
    return dataclasses.replace(settings, **adopt)


def planner_for(args, settings, log):
    """The :class:`pfnav.planning.Planner` of ``pfnav plan`` and the summary's ``model``
    record (None without ``--model`` / ``--save-model``)."""
    from pfnav.planning import Planner
    from pfnav.planning.model_file import PlanModel

    if args.model is None:
        return Planner(settings), None
    t0 = time.perf_counter()
    model = PlanModel.load(args.model)
    planner = Planner(with_model_settings(settings, args, model)).load_model(args.model)
    seconds = time.perf_counter() - t0
    log(
        f"model: {args.model}: {model.describe()}, {model.n_samples} samples; reusing its "
        f"operators (no snapshots, no operators stage) ({seconds:.2f} s to load)"
    )
    record = {
        "file": str(args.model),
        "basis_shape": list(model.basis.shape),
        "operators": model.method,
        "vehicle": model.settings["vehicle"],
        "fitted_extent": list(model.extent),
        "reused": ["snapshots", "operators"],
        "load_seconds": seconds,
    }
    return planner, record


def save_model_after(args, planner, record, log):
    """``--save-model FILE``: write the model the plan used; the summary's record."""
    if args.save_model is None:
        return record
    t0 = time.perf_counter()
    path = planner.save_model(args.save_model)
    seconds = time.perf_counter() - t0
    log(f"model: wrote {path} ({seconds:.2f} s)")
    return {**(record or {}), "saved": str(Path(path)), "save_seconds": seconds}
