"""The ``pfnav`` command line: ``pfnav plan`` plans a path on a terrain file.

``pfnav plan --terrain FILE --start X Y --goal X Y [...] --out DIR`` reads a
traversability or elevation grid (:mod:`pfnav.maps.grids`), plans with pfnav's convex
program from a small disc around the start to the goal disc, runs the closed loop from
the start point (:func:`pfnav.planning.plan_to_goal`) and writes

``DIR/path.csv``      t, x1, x2, u1, u2 (seconds, file units, file units per second); for
                      the car t, x1, x2, heading_deg, u1 (speed), u2 (yaw rate, rad/s)
``DIR/summary.json``  reached, collided, traversability (∫ b ds), length, time, seconds,
                      solver_status, gamma, ... and the baseline for comparison
                      (``--baseline``: its name, seconds, ∫ b ds, length)
``DIR/plan.png``      the map with the path
``DIR/path.geojson``  the path as a LineString in the input's CRS, with properties
                      reached, ∫ b ds, length, time, vehicle (only when the map has a CRS)

Exit status: 0 when the closed loop reached the goal, 1 when it did not (the outputs are
written) or the solver failed, 2 on bad input (one line on stderr naming the value and
what was expected; nothing is written). Outputs are written in a temporary directory
beside ``DIR`` and moved in at the end, so a failed run never leaves half an output.

No user file is lost: ``DIR`` must be new, empty, or an earlier plan (its summary.json
says ``"written_by": "pfnav plan"`` and lists its ``"outputs"``); a rerun replaces
pfnav's own outputs and keeps every other file (:func:`pfnav.cli_plan.earlier_outputs`). Any other
non-empty ``DIR`` is refused with exit status 2.

The planner options are built from the fields of :class:`pfnav.planning.PlanSettings`
(:func:`pfnav.cli_options.add_settings_options`): each default and help text is written
once, there. The plan command's run and outputs are :mod:`pfnav.cli_plan`, the fit command
and model files :mod:`pfnav.cli_model`.
"""

from __future__ import annotations

import argparse
import sys

from pfnav.cli_model import add_fit_parser, run_fit
from pfnav.cli_options import add_settings_options
from pfnav.cli_plan import run_plan
from pfnav.errors import InfeasibleProblemError, InputError

DEFAULT_OUT = "pfnav-plan"


class _Parser(argparse.ArgumentParser):
    """Argument errors as one line (and exit status 2), not the usage block."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    from pfnav.planning import PlanSettings

    parser = _Parser(
        prog="pfnav",
        description=(
            "Data-driven convex off-road navigation with Perron-Frobenius transfer operators "
            "(a reproduction of Moyalan, Chen, Vaidya)."
        ),
        epilog=(
            "example: pfnav plan --terrain data/terrains/hill_and_pit.csv --extent -3.5 3.5 "
            "-3.5 3.5 --normalise-max --start -3 -3 --goal 3 3 --out out/hill"
        ),
    )
    parser.add_argument("--version", action="version", version="%(prog)s " + _version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    plan = sub.add_parser(
        "plan",
        help="plan a path on a terrain grid from a start point to a goal disc",
        description=(
            "Plan with pfnav's convex program (the paper's formulation: sink, obstacles as "
            "v = 0, control bounds, perspective cost, traversability budget gamma, ratio "
            "feedback) on a traversability or elevation grid, run the closed loop from the "
            "start and write DIR/path.csv, DIR/summary.json and DIR/plan.png. Exit status: "
            "0 reached, 1 not reached or solver failure, 2 bad input."
        ),
    )
    g = plan.add_argument_group("terrain")
    g.add_argument(
        "--terrain",
        required=True,
        metavar="FILE",
        help="map file: .csv (comma-separated rows), .npy (2-D array) or .npz (one array "
        "'traversability' or 'elevation'; optional 'extent', or matplotlib's 'xmin, xmax, "
        "ymin, ymax'; optional boolean 'obstacle_mask'); .tif/.tiff GeoTIFF (extent and CRS "
        "from the file, nodata cells are obstacles; a geographic CRS is projected to local "
        "metres); .yaml/.yml ROS map_server map with its PGM (occupied cells are obstacles, "
        "grey level -> traversability as in pfnav.maps.ros). Required.",
    )
    g.add_argument(
        "--kind",
        choices=("traversability", "elevation"),
        default=None,
        help="what the values are (default: the NPZ array's name; traversability for "
        "CSV/NPY and ROS maps; elevation for GeoTIFF)",
    )
    g.add_argument(
        "--extent",
        nargs=4,
        type=float,
        metavar=("XMIN", "XMAX", "YMIN", "YMAX"),
        default=None,
        help="coordinates of the first and last cell centres (default: the NPZ's own; "
        "required for CSV and NPY)",
    )
    g.add_argument(
        "--orientation",
        choices=("lower", "upper", "ij"),
        default="lower",
        help="file layout: 'lower' rows along x2 from x2_min, columns along x1 (the authors' "
        "sheets); 'upper' rows from x2_max (north-up rasters); 'ij' axis 0 along x1 "
        "(default: lower)",
    )
    g.add_argument(
        "--lonlat",
        action="store_true",
        help="CSV/NPY/NPZ only: the extent is longitude/latitude in degrees: plan in km "
        "east/north of the south-west corner (a flat local projection; a GeoTIFF's CRS is "
        "used instead when known) (default: off)",
    )
    g.add_argument(
        "--band",
        type=int,
        default=1,
        metavar="N",
        help="GeoTIFF only: the band to read, 1-based (default: 1)",
    )
    g.add_argument(
        "--unknown",
        choices=("obstacle", "free"),
        default="obstacle",
        help="ROS maps only: unknown cells are obstacles or free (default: obstacle)",
    )
    g.add_argument(
        "--normalise-max",
        action="store_true",
        help="divide traversability values by their maximum, as the authors' code does "
        "(default: off)",
    )
    g.add_argument(
        "--weights",
        nargs=3,
        type=float,
        metavar=("WE", "WS", "WR"),
        default=[0.4, 0.4, 0.2],
        help="elevation only: b = WE N(elevation) + WS N(slope) + WR N(roughness), N = "
        "min-max normalisation, weights normalised to sum 1 (default: 0.4 0.4 0.2)",
    )
    g.add_argument(
        "--window",
        type=int,
        default=3,
        metavar="K",
        help="elevation only: roughness = std of elevation over K x K cells (default: 3)",
    )
    g = plan.add_argument_group("task")
    g.add_argument(
        "--start",
        nargs="+",
        type=float,
        required=True,
        metavar="X Y [HEADING]",
        help="start point in the map's coordinates (its CRS for a GeoTIFF); dubins: an "
        "optional heading in degrees counter-clockwise from +x (left out: any heading, the "
        "start density uniform on the circle). Required.",
    )
    g.add_argument(
        "--goal",
        nargs="+",
        type=float,
        required=True,
        metavar="X Y [HEADING]",
        help="centre of the goal disc in the map's coordinates; dubins: an optional goal "
        "heading in degrees (within half a heading spacing). Required.",
    )
    g.add_argument(
        "--lonlat-points",
        action="store_true",
        help="--start and --goal are LON LAT in degrees (WGS84), converted with the "
        "GeoTIFF's CRS (default: off, they are in the map's CRS)",
    )
    g.add_argument(
        "--obstacle",
        nargs="+",
        type=float,
        action="extend",
        default=[],
        metavar="X Y R",
        help="hard obstacle disc(s), as triples X Y R; repeatable (default: none)",
    )
    groups = {
        "task": g,
        "vehicle": plan.add_argument_group("vehicle"),
        "planner": plan.add_argument_group("planner"),
    }
    add_settings_options(groups, PlanSettings)
    g = plan.add_argument_group("output")
    g.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help="output directory: new, empty, or an earlier pfnav plan, whose outputs are replaced "
        f"(files pfnav did not write are kept) (default: {DEFAULT_OUT})",
    )
    g.add_argument(
        "--quiet", action="store_true", help="no progress lines on stderr (default: off)"
    )
    g.add_argument(
        "--model",
        metavar="FILE",
        default=None,
        help="plan with the model of FILE (written by 'pfnav fit' or --save-model): no "
        "snapshots, no operators; the map must have the model's aspect ratio (default: learn)",
    )
    g.add_argument(
        "--save-model",
        metavar="FILE",
        default=None,
        help="also write the model the plan used to FILE (.npz) (default: none)",
    )
    add_fit_parser(sub)
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("pfnav")
    except Exception:  # not installed (running from a checkout)
        return "0+unknown"


def _suppress_defaults(parser: argparse.ArgumentParser) -> None:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _suppress_defaults(sub)
        elif action.dest != "help":
            action.default = argparse.SUPPRESS


def given_options(argv) -> frozenset[str]:
    """The option names (``dest``) given on the command line ``argv``, whatever their value:
    ``--seed 0`` is given even though 0 is the default (a model's values may replace only
    the options not given)."""
    parser = build_parser()
    _suppress_defaults(parser)
    return frozenset(vars(parser.parse_args(argv)))


# -- entry point ----------------------------------------------------------------------------------
def main(argv=None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, argument errors
        return int(exc.code or 0)
    args.given = given_options(sys.argv[1:] if argv is None else argv)
    if args.command is None:
        parser.print_help()
        return 0

    def log(message: str) -> None:
        if not args.quiet:
            print(f"[pfnav] {message}", file=sys.stderr, flush=True)

    try:
        if args.command == "fit":
            return run_fit(args, log)
        return run_plan(args, log)
    except InputError as exc:
        print(f"pfnav: error: {exc}", file=sys.stderr)
        return 2
    except InfeasibleProblemError as exc:
        print(f"pfnav: solver failure: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
