"""The settings of a plan (:class:`PlanSettings`): every one a config key and, where the
command line exposes it, a ``pfnav plan`` option.

Each field carries its help text (and ``--flag``) in ``dataclasses.field(metadata=...)``:
:mod:`pfnav.cli_options` builds the command line's options from them, so a default and its
help are written once.
Defaults that differ by vehicle (the operator backend, the budget's factor) are ``None``
here and the vehicle's (:mod:`pfnav.planning.vehicles`) otherwise.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from pfnav.baselines.fast_marching import POOLED_MAX_SIDE
from pfnav.errors import InputError
from pfnav.planning.baselines import BASELINES
from pfnav.program.gamma_row import TIME_WEIGHT, TRAVERSABILITY_PER

#: the objective's charge per unit of lost mass where ``PlanSettings.loss_penalty`` is None
#: (:meth:`pfnav.planning.methods.PlanMethod.loss_penalty`).
#: The forward-only car: on the pipeline suite's worlds as a forward-only car (25 x 25 x 8,
#: turning radius 0.5 m, 50 starts per world; dev 0-19 / held-out 1000-1009, one run per
#: value) 300 reached 994 / 1000 and 491 / 500, median 1.135 / 1.148 x fast marching; 3000
#: 996 / 1000 and 494 / 500, 1.139 / 1.138; 10 000 996 / 1000 and 494 / 500, 1.145 /
#: 1.138; 0 collided in each. On Example 2's curvature car (36 x 36 x 16, 200 starts) 3000
#: reached 200 (300: 198): with 300 its plan lost 4.8 % of the mass through a face to save
#: control effort, 0.3 % with 3000. Under noise (losses the plan cannot avoid) the charge
#: of the noise sweep, 300.
LOSS_PENALTIES = {"forward_only": 3000.0, "noise": 300.0}


def setting(default, help: str, flag: str | None = None, **cli):
    """A settings field whose ``metadata`` holds its help text and command-line option.

    ``cli`` may give ``metavar``, ``type`` (argparse's, for a ``None`` default),
    ``choices``, ``parse`` (a converter applied after argparse that raises
    :class:`InputError`) and ``default_text`` (how the help states a ``None`` default).
    """
    return field(default=default, metadata={"help": help, "flag": flag, **cli})


def parse_gamma(text):
    """``"auto"`` or a positive number (the ``--gamma`` option)."""
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"--gamma {text!r}; expected a positive number or 'auto'") from None
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"--gamma {text!r}; expected a positive number or 'auto'")
    return value


def parse_rbf(text):
    """``"auto"`` or an integer >= 4 (the ``--rbf`` option)."""
    if text == "auto":
        return "auto"
    try:
        value = int(str(text))
    except (TypeError, ValueError):
        raise InputError(f"--rbf {text!r}; expected an integer >= 4 or 'auto'") from None
    if value < 4:
        raise InputError(f"--rbf {text!r}; expected an integer >= 4 or 'auto'")
    return value


def parse_headings(text):
    """An integer >= 4 (the ``--headings`` option: the car's RBF centres on the heading
    circle)."""
    try:
        value = int(str(text))
    except (TypeError, ValueError):
        raise InputError(
            f"--headings {text!r}; expected an integer >= 4 (RBF centres on the heading circle)"
        ) from None
    if value < 4:
        raise InputError(
            f"--headings {text!r}; expected an integer >= 4 (RBF centres on the heading circle)"
        )
    return value


def parse_budget(text):
    """A positive number of seconds (the ``--budget`` option)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"--budget {text!r}; expected a positive number of seconds") from None
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"--budget {text!r}; expected a positive number of seconds")
    return value


def parse_baseline_cells(text):
    """An integer >= 2 (the ``--baseline-cells`` option)."""
    try:
        value = int(str(text))
    except (TypeError, ValueError):
        raise InputError(
            f"--baseline-cells {text!r}; expected an integer >= 2 (cells a side)"
        ) from None
    if value < 2:
        raise InputError(f"--baseline-cells {text!r}; expected an integer >= 2 (cells a side)")
    return value


def parse_noise(text):
    """A number >= 0 (the ``--noise`` option)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"--noise {text!r}; expected a number >= 0 (per sqrt(second))") from None
    if not (np.isfinite(value) and value >= 0):
        raise InputError(f"--noise {text!r}; expected a number >= 0 (per sqrt(second))")
    return value


def parse_probability(text):
    """None or a probability in [0, 1] (the ``--collision-probability`` option)."""
    if text is None:
        return None
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(
            f"--collision-probability {text!r}; expected a probability 0 <= EPS <= 1"
        ) from None
    if not (np.isfinite(value) and 0 <= value <= 1):
        raise InputError(f"--collision-probability {text!r}; expected a probability 0 <= EPS <= 1")
    return value


def parse_gamma_per(text):
    """``"auto"`` (the vehicle's default), ``"time"`` or ``"distance"`` (the ``--gamma-per``
    option: what the gamma row charges, :mod:`pfnav.program.gamma_row`)."""
    if text not in ("auto", *TRAVERSABILITY_PER):
        raise InputError(
            f"--gamma-per {text!r}; expected one of {['auto', *TRAVERSABILITY_PER]} (what the "
            "gamma row charges: E[∫ b dt], or E[∫ b ds] / --speed + --time-weight E[∫ b dt])"
        )
    return text


def parse_time_weight(text):
    """A finite number >= 0 (the ``--time-weight`` option)."""
    message = (
        f"--time-weight {text!r}; expected a number >= 0 (the charge per unit time beside "
        "the charge per distance of --gamma-per distance)"
    )
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(message) from None
    if not (np.isfinite(value) and value >= 0):
        raise InputError(message)
    return value


def parse_baseline(text):
    """A name of :data:`BASELINES` (the ``--baseline`` option)."""
    if text not in BASELINES:
        raise InputError(f"--baseline {text!r}; expected one of {sorted(BASELINES)}")
    return text


@dataclass(frozen=True)
class PlanSettings:
    """Settings of :func:`plan_to_goal` (every one is a config key / CLI option).

    Lengths marked *file units* are in the terrain's units; the rest are in basis spacings
    or in the planning frame (module docstring).
    """

    n_rbf: int | str = setting(
        "auto",
        "RBF centres along the extent's longer side, the other side in proportion; 'auto' "
        "picks them from the goal radius, the narrowest passage and the map's cells, within "
        "--budget (choose_resolution)",
        "--rbf",
        metavar="N",
        parse=parse_rbf,
    )
    budget: float = setting(
        60.0,
        "--rbf auto: seconds the stages that grow with the resolution (snapshots, operators, "
        "program, solve, closed loop) may take, by the cost model COST_MODELS (measured CPU "
        "seconds on a 2-core machine); the map-sized stages (read, features, baselines, "
        "plot) come on top",
        "--budget",
        metavar="SECONDS",
        parse=parse_budget,
    )
    sigma_factor: float = setting(0.5, "sigma = factor x spacing (paper Sec. V)")
    cutoff: float = setting(4.0, "RBFs truncated beyond this many sigma")
    samples_per_rbf: int = setting(
        40, "snapshot samples per RBF (Sobol, seeded)", "--samples-per-rbf", metavar="Q"
    )
    seed: int = setting(0, "seed of the snapshot samples", "--seed", metavar="S")
    dt: float = setting(0.01, "frame time step of the snapshots and of the closed loop")
    regularization: float = setting(
        1.0e-3, "Tikhonov weight of EDMD (see config comment: essential)"
    )
    drop_tolerance: float = setting(1.0e-3, "generator entries below this fraction are dropped")
    gamma: float | str = setting(
        "auto",
        "budget of the expected accumulated traversability E[∫ b dt] (b x seconds), or "
        "'auto' = gamma factor x the smallest feasible value",
        "--gamma",
        metavar="G",
        parse=parse_gamma,
    )
    gamma_factor: float | None = setting(
        None,
        "factor of --gamma auto: the budget is this x the smallest feasible gamma, so that the "
        "program minimises E[∫ b dt] first and spends the slack on time and effort",
        "--gamma-factor",
        metavar="F",
        type=float,
        default_text="1.01 (the point's: the suite's and the scale sweep's; the car's: the car suite's)",
    )
    gamma_per: str = setting(
        "auto",
        "what the gamma row (--gamma, summary.json's gamma, min_gamma, "
        "predicted_traversability and gamma_row) charges: 'time', the paper's E[∫ b dt], or "
        "'distance', E[∫ b ds] / --speed + --time-weight x E[∫ b dt] (--vehicle dubins "
        "without --noise; the reference speed is the car's top speed --speed, so both rows "
        "are in b x seconds and agree at full speed up to the time term)",
        "--gamma-per",
        metavar="{auto,time,distance}",
        parse=parse_gamma_per,
        default_text="auto: distance for the car that backs up (the car suite's), time otherwise",
    )
    time_weight: float = setting(
        TIME_WEIGHT,
        "--gamma-per distance: the charge per unit time beside the charge per distance, so "
        "that turning on the spot, which moves no distance, is not free",
        "--time-weight",
        metavar="W",
        parse=parse_time_weight,
    )
    speed: float = setting(
        1.0,
        "speed bound |u_j| <= V per axis, file units per second",
        "--speed",
        metavar="V",
    )
    goal_radius: float | None = setting(
        None,
        "radius of the goal disc, file units",
        "--goal-radius",
        metavar="R",
        type=float,
        default_text="2.5 RBF spacings",
        group="task",
    )
    start_radius: float | None = setting(
        None,
        "h0 is uniform on a disc of this radius around the start, file units",
        "--start-radius",
        metavar="R",
        type=float,
        default_text="one RBF spacing",
        group="task",
    )
    sink_margin_spacings: float = setting(
        1.0, "sink: centres more than this many spacings inside the goal disc"
    )
    obstacle_margin_spacings: float = setting(1.0, "obstacles inflated by this many spacings")
    boundary_layers: int = setting(2, "layers of centres at each face with no outward flux")
    quadrature_per_spacing: int | None = setting(
        None, "quadrature nodes per spacing (None: fine enough to see every grid cell)"
    )
    q_weight: float = setting(1.0, "weight of the distance-to-sink cost")
    control_weight: float = setting(1.0, "weight of the control cost")
    t_max_factor: float = setting(
        3.0, "closed-loop time limit: factor x (w1 + w2) / speed (frame units)"
    )
    frame_size: float = setting(7.0, "longer side of the planning frame")
    vehicle: str = setting(
        "point",
        "'point' moves in any direction (single integrator, |u_j| <= --speed per axis); "
        "'dubins' is a car (x' = u1 (cos th, sin th), th' = u2; |u1| <= --speed, "
        "|u2| <= --yaw-rate; forward only unless --reverse)",
        "--vehicle",
        choices=("point", "dubins"),
        group="vehicle",
    )
    operators: str | None = setting(
        None,
        "operator backend: 'upwind' (the project's upwind Markov chain, the default and the "
        "car's only one), or the paper's Galerkin generators on the RBFs 'ansdmd', 'edmd', "
        "'nsdmd'",
        "--operators",
        choices=("upwind", "ansdmd", "nsdmd", "edmd"),
        type=str,
        default_text="upwind",
    )
    solve_via: str = setting(
        "auto",
        "how the program is solved: 'policy_iteration' (the chain's program as a Markov "
        "decision problem, with a duality-gap certificate), 'conic' (Clarabel) or 'auto' "
        "(policy iteration wherever the program is an MDP: the chain without loss budgets "
        "or a curvature cone; Clarabel otherwise); summary.json 'solver' names the one used",
        "--solve-via",
        choices=("auto", "policy_iteration", "conic"),
    )
    feedback: str = setting(
        "auto",
        "the closed loop's law: 'value' (a one-step look-ahead on the value function, defined "
        "everywhere; needs policy iteration), 'ratio' (the paper's u = Psi^T w / Psi^T v) or "
        "'auto' (value where the solve gives a value function, ratio otherwise)",
        "--feedback",
        choices=("auto", "value", "ratio"),
    )
    isotropic_speed: bool = setting(
        True,
        "point: also |u|_2 <= --speed (the same speed in every direction, so that ∫ b dt = "
        "∫ b ds / speed at full speed; the per-axis box alone lets the diagonal be sqrt 2 "
        "faster)",
    )
    yaw_rate: float = setting(
        1.0, "dubins: yaw-rate bound |u2| <= W, rad/s", "--yaw-rate", metavar="W", group="vehicle"
    )
    turning_radius: float | None = setting(
        None,
        "dubins: smallest turning radius in map units (curvature |u2 / u1| <= 1/R; forward only)",
        "--turning-radius",
        metavar="R",
        type=float,
        default_text="none",
        group="vehicle",
    )
    reverse: bool = setting(
        False,
        "dubins: allow backing up (u1 < 0); not with --turning-radius",
        "--reverse",
        action="store_true",
        group="vehicle",
    )
    n_headings: int = setting(
        8,
        "dubins: RBF centres on the heading circle, 360 / N degrees apart (the basis is "
        "N_x1 x N_x2 x N; the program, the operators and --rbf auto's budget grow with it); "
        "ignored by --vehicle point, as --yaw-rate and --turning-radius are",
        "--headings",
        metavar="N",
        parse=parse_headings,
        group="vehicle",
    )
    chain_bandwidth: float = setting(0.5, "upwind chain: velocity kernel width / sigma")
    chain_stencil: str = setting("diagonal", "upwind chain: 8-neighbour moves in position")
    obstacle_layers: int = setting(
        2, "upwind chain: layers of centres next to obstacles with no flux towards them"
    )
    loss_budget: float = setting(
        0.05, "upwind chain, forward-only car: fraction of mass allowed into obstacles / out"
    )
    loss_penalty: float | None = setting(
        None,
        "upwind chain, forward-only car, --noise or --collision-probability: objective charge "
        f"per unit of lost mass (default: {LOSS_PENALTIES['forward_only']:g} for the "
        f"forward-only car, {LOSS_PENALTIES['noise']:g} under noise; LOSS_PENALTIES)",
        type=float,
        default_text=(
            f"{LOSS_PENALTIES['forward_only']:g} (forward-only car) / "
            f"{LOSS_PENALTIES['noise']:g} (noise)"
        ),
    )
    noise: float = setting(
        0.0,
        "process noise s the plan knows, dx = (f + g u) dt + s dW (file units per sqrt(second) "
        "on the position; dubins: rad per sqrt(second) on the heading too): the upwind chain "
        "gets its diffusion, obstacles absorb, lost mass is charged the loss penalty "
        f"({LOSS_PENALTIES['noise']:g} a unit), and the closed loop runs with the same noise "
        "(seeded by --seed)",
        "--noise",
        metavar="S",
        parse=parse_noise,
    )
    collision_probability: float | None = setting(
        None,
        "upper bound EPS on the predicted probability of entering an (inflated) obstacle, "
        "P(hit) <= EPS, a linear row of the program (upwind chain; with --noise the mass the "
        "chain absorbs in the obstacles is that probability); summary.json reports the "
        "predicted collision and exit probabilities",
        "--collision-probability",
        metavar="EPS",
        parse=parse_probability,
        default_text="none (with --noise: no bound, collisions charged the loss penalty)",
    )
    solver: str = setting("CLARABEL", "cvxpy solver")
    map_quadrature: str = setting(
        "sample",
        "how the program sees the map on its quadrature cells: 'sample' (the bilinear map at "
        "each node) or 'average' (the mean of the map's cells in each quadrature cell)",
    )
    baseline: str = setting(
        "fast_marching",
        "the reference path beside the plan (summary.json 'baseline'): 'fast_marching' (the "
        "continuous optimum of ∫ b ds on the map pooled to --baseline-cells a side, about 1 s "
        "at 4000 x 4000), 'grid_optimum' (the exact optimum over 8-connected paths of the "
        "map's cells, about 20 s at 4000 x 4000) or 'none'",
        "--baseline",
        metavar="NAME",
        parse=parse_baseline,
    )
    baseline_cells: int = setting(
        POOLED_MAX_SIDE,
        "--baseline fast_marching: most cells a side of the grid it runs on (the map's cell "
        "means; finer where a narrow gap or a small goal disc needs it)",
        "--baseline-cells",
        metavar="N",
        parse=parse_baseline_cells,
    )
    baseline_process_cells: int = setting(
        1_000_000,
        "the baseline search runs in a separate process, beside the learning (the second "
        "core), on maps of at least this many cells (0: always, -1: never)",
    )

    @classmethod
    def from_config(cls, spec: dict | None) -> PlanSettings:
        spec = dict(spec or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(spec) - names)
        if unknown:
            raise InputError(
                f"unknown plan settings {unknown}; expected keys among {sorted(names)}"
            )
        return cls(**spec)

    def check(self) -> None:
        if self.n_rbf != "auto":
            parse_rbf(self.n_rbf)
        parse_budget(self.budget)
        parse_headings(self.n_headings)
        if self.map_quadrature not in MAP_QUADRATURES:
            raise InputError(
                f"map quadrature {self.map_quadrature!r}; expected one of {MAP_QUADRATURES}"
            )
        if not (np.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"speed {self.speed!r}; expected a positive number")
        if isinstance(self.gamma, str):
            if self.gamma != "auto":
                raise InputError(f"gamma {self.gamma!r}; expected a positive number or 'auto'")
        elif not (np.isfinite(self.gamma) and self.gamma > 0):
            raise InputError(f"gamma {self.gamma!r}; expected a positive number or 'auto'")
        if self.gamma_factor is not None and not self.gamma_factor >= 1:
            raise InputError(f"gamma factor {self.gamma_factor!r}; expected a number >= 1")
        for name in ("goal_radius", "start_radius"):
            val = getattr(self, name)
            if val is not None and not (np.isfinite(val) and val > 0):
                raise InputError(f"{name.replace('_', ' ')} {val!r}; expected a positive number")
        if int(self.samples_per_rbf) < 1:
            raise InputError(f"samples per RBF {self.samples_per_rbf!r}; expected an integer >= 1")
        parse_noise(self.noise)
        if self.loss_penalty is not None and not (
            np.isfinite(self.loss_penalty) and self.loss_penalty >= 0
        ):
            raise InputError(
                f"loss penalty {self.loss_penalty!r}; expected a number >= 0 (objective units "
                "per unit of lost mass) or None (the plan's default)"
            )
        parse_probability(self.collision_probability)
        parse_gamma_per(self.gamma_per)
        parse_time_weight(self.time_weight)
        parse_baseline(self.baseline)
        parse_baseline_cells(self.baseline_cells)
        for name, allowed in (
            ("solve_via", SOLVE_VIAS),
            ("feedback", FEEDBACK_CHOICES),
        ):
            if getattr(self, name) not in allowed:
                raise InputError(
                    f"{name.replace('_', ' ')} {getattr(self, name)!r}; expected one of {allowed}"
                )


#: how the program sees the map (``PlanSettings.map_quadrature``)
MAP_QUADRATURES = ("sample", "average")
#: ``PlanSettings.solve_via`` and ``feedback`` values
SOLVE_VIAS = ("auto", "policy_iteration", "conic")
FEEDBACK_CHOICES = ("auto", "value", "ratio")
