"""How many RBF centres a plan uses (``--rbf auto``): :func:`choose_resolution`.

Lower bounds from the task (a sink inside the goal disc, centres across the narrowest
passage between start and goal), an upper bound from the budget by the cost model
:data:`COST_MODELS` of the solve path the plan will take.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pfnav.baselines.grid_planners import bottleneck_clearance
from pfnav.errors import InputError
from pfnav.learning.basis import spacing_of

if TYPE_CHECKING:
    from pfnav.planning.settings import PlanSettings


def basis_shape(extent, n_rbf: int) -> tuple[int, int]:
    """``n_rbf`` centres along the longer side, the other side in proportion (>= 4)."""
    w1, w2 = extent[1] - extent[0], extent[3] - extent[2]
    longer = max(w1, w2)
    return tuple(max(4, int(round(n_rbf * w / longer))) for w in (w1, w2))


#: ``--rbf auto`` never goes below this many centres along the longer side unless the map has
#: fewer cells or the budget allows fewer (the default before ``auto``)
BASE_N_RBF = 25
#: the base per (vehicle, solve path): policy iteration's solve is cheap enough for 50 for
#: the point (2 500 centres, about 1 s a plan; measured on random hill maps: 50 gave
#: 1.00-1.09 x fast marching where 25 gave up to 1.47 x) and 35 for the car (9 800
#: centres with 8 headings, about 5 CPU s; on the car suite's worst dev seeds 3 / 16 and
#: held-out 1003: 1.20 / 1.21 / 1.36 x fast marching at 25, 1.04 / 1.17 / 1.36 at 35,
#: 1.04 / 1.17 / 1.30 at 50 for 3-4 x the seconds)
BASE_N_RBF_BY_VIA = {
    ("point", "conic"): BASE_N_RBF,
    ("dubins", "conic"): BASE_N_RBF,
    ("point", "policy_iteration"): 50,
    ("dubins", "policy_iteration"): 35,
}
#: a turning radius R needs a spacing of at most R / TURN_SPACINGS: the inflated obstacle
#: and the start disc (a spacing each) leave a car heading at an obstacle room to turn
#: (the obstacle-ahead family of tests/program/test_mdp_car.py reaches at R = 1.7 spacings)
TURN_SPACINGS = 1.5
#: a passage needs ``margin + PASSAGE_SPACINGS`` spacings of clearance: the inflated obstacles
#: leave ``2 * PASSAGE_SPACINGS`` spacings across it, two or three centres
PASSAGE_SPACINGS = 1.0
#: the sink needs ``margin + SINK_SPACINGS`` spacings of goal radius: a disc of one spacing
#: of centres inside the goal (three to five centres)
SINK_SPACINGS = 1.0
#: Cost model of the resolution-dependent stages (snapshots, operators, smallest gamma,
#: solve, closed loop) of one plan: CPU seconds ~ a * P ** k for P basis functions, per
#: (vehicle, operator backend, solve path). The conic rows were fitted by
#: ``benchmarks/bench_plan_map.py --fit`` on 2026-12-16 (load 9-11, P from 100 to 1 600;
#: edmd and nsdmd use A-NSDMD's constants, not measured); the policy-iteration row by the
#: same benchmark on 2026-12-21 on the idle machine (load 0.96), fitted on its points from
#: 10^4 centres up, where the budget decides (P = 10^4 / 2.25 x 10^4 / 4 x 10^4: 1.76 /
#: 6.99 / 14.75 CPU s; below 10^4 a fixed ~0.7 s dominates, which the base resolution
#: covers). Beyond the fitted range the
#: model is an extrapolation. The budget is a target, not a limit: a plan's time also
#: depends on the map, the solver's iterations and the machine's load.
COST_MODELS = {
    ("point", "ansdmd", "conic"): (0.03507, 0.888),
    ("point", "edmd", "conic"): (0.03507, 0.888),
    ("point", "nsdmd", "conic"): (0.03507, 0.888),
    ("point", "upwind", "conic"): (0.2157, 0.409),
    ("point", "upwind", "policy_iteration"): (1.35e-6, 1.53),
    ("dubins", "upwind", "conic"): (0.1602, 0.564),
    # the car by policy iteration: pfnav plan on the car suite's seeds 3, 16, 1003 on
    # 2026-12-21 (P = 5 000 / 9 800 / 20 000: 3.2 / 5.0-5.5 / 16-27 CPU s), through the
    # first and the largest of the last
    ("dubins", "upwind", "policy_iteration"): (4.19e-5, 1.32),
}


#: the largest grid (centres, headings included) a corridor refinement builds (its
#: per-centre arrays, not its solve, grow with the grid: about 1 KB a centre)
MAX_CORRIDOR_GRID = 4_000_000


def predicted_seconds(vehicle: str, operators: str, n_basis: int, via: str = "conic") -> float:
    """CPU seconds of the resolution-dependent stages by :data:`COST_MODELS`."""
    key = (vehicle, operators, via)
    if key not in COST_MODELS:
        raise InputError(f"no cost model for {key}; expected one of {sorted(COST_MODELS)}")
    a, k = COST_MODELS[key]
    return float(a * float(n_basis) ** k)


@dataclass(frozen=True)
class ResolutionChoice:
    """What ``--rbf auto`` chose and why.

    Attributes
    ----------
    n_rbf : int            centres along the extent's longer side
    n_basis : int          basis functions (headings included)
    predicted_seconds : float  :func:`predicted_seconds` of ``n_basis``
    reasons : tuple of str     one clause per bound that was considered
    corridor : bool            the grid is too fine for the budget as a whole: the plan
                               solves it only in a corridor round the reference path
    """

    n_rbf: int
    n_basis: int
    predicted_seconds: float
    reasons: tuple
    corridor: bool = False

    def describe(self) -> str:
        return "; ".join(self.reasons)


def n_rbf_for_spacing(extent, spacing: float) -> int:
    """The fewest centres along the longer side whose spacing is at most ``spacing``."""
    longer = max(extent[1] - extent[0], extent[3] - extent[2])
    n = max(4, int(math.ceil(longer / spacing)) + 1)
    while spacing_of(extent, basis_shape(extent, n)) > spacing * (
        1 + 1e-12
    ):  # the shorter side is rounded
        n += 1
    return n


def task_bounds(settings, extent, start, goal, blocked, mask_cell_diagonal: float = 0.0):
    """The hard lower bounds of the task (centres along the longer side) and their reasons:
    a sink inside the goal disc, centres across the narrowest passage (choose_resolution)."""
    s = settings
    hard, why = 4, []
    if s.goal_radius is not None:
        n_goal = n_rbf_for_spacing(
            extent, float(s.goal_radius) / (s.sink_margin_spacings + SINK_SPACINGS)
        )
        hard = max(hard, n_goal)
        why.append(f"goal radius {float(s.goal_radius):g} needs >= {n_goal}")
    if s.vehicle == "dubins" and s.turning_radius is not None:
        n_turn = n_rbf_for_spacing(extent, float(s.turning_radius) / TURN_SPACINGS)
        hard = max(hard, n_turn)
        why.append(f"turning radius {float(s.turning_radius):g} needs >= {n_turn}")
    r = bottleneck_clearance(
        blocked, extent, start, goal, 0.0 if s.goal_radius is None else float(s.goal_radius)
    )
    r_eff = r - mask_cell_diagonal / 2
    if np.isfinite(r) and r_eff > 0:
        n_gap = n_rbf_for_spacing(extent, r_eff / (s.obstacle_margin_spacings + PASSAGE_SPACINGS))
        hard = max(hard, n_gap)
        why.append(f"narrowest passage (clearance {r:.3g}) needs >= {n_gap}")
    return hard, why


def choose_resolution(
    settings: PlanSettings,
    extent,
    map_shape: tuple[int, int],
    start,
    goal,
    blocked,
    operators: str,
    mask_cell_diagonal: float = 0.0,
    via: str = "conic",
    refine: bool = False,
) -> ResolutionChoice:
    """``--rbf auto``: centres along the longer side from the task and the budget.

    Lower bounds: :data:`BASE_N_RBF_BY_VIA` of the vehicle and solve path (or the map's cells along its longer side, if fewer:
    a basis finer than the map adds no information); a given goal radius R needs a sink,
    spacing <= R / (sink margin + :data:`SINK_SPACINGS`); obstacles need the widest
    passage from start to goal (:func:`pfnav.baselines.grid_planners.bottleneck_clearance`, clearance r)
    to keep centres across it after the inflation, spacing <= r / (obstacle margin +
    :data:`PASSAGE_SPACINGS`); a car's turning radius R, spacing <= R /
    :data:`TURN_SPACINGS`. Upper bound: the largest resolution whose
    :func:`predicted_seconds` fit in ``settings.budget``. The goal and passage bounds are
    hard (without them the program has no sink or no way through): where the budget is
    below them, ``refine=True`` takes the hard bound with ``corridor=True`` (the plan
    solves only a corridor of it, :mod:`pfnav.planning.refinement`), else (or beyond
    :data:`MAX_CORRIDOR_GRID`) an :class:`InputError` names both.
    """
    s = settings
    heads = int(s.n_headings) if s.vehicle == "dubins" else 1

    def basis_size(n):
        return int(np.prod(basis_shape(extent, n))) * heads

    reasons = []
    n_cells = max(map_shape)
    wanted = BASE_N_RBF_BY_VIA.get((s.vehicle, via), BASE_N_RBF)
    base = min(wanted, max(4, n_cells))
    reasons.append(
        f"base {base}" + (f" (the map has {n_cells} cells a side)" if base < wanted else "")
    )
    hard, hard_why = task_bounds(s, extent, start, goal, blocked, mask_cell_diagonal)
    reasons.extend(hard_why)
    want = max(base, hard)
    n_budget = want  # the largest resolution up to want that fits in the budget
    while (
        n_budget >= 4
        and predicted_seconds(s.vehicle, operators, basis_size(n_budget), via) > s.budget
    ):
        n_budget -= 1
    if n_budget < want:
        reasons.append(f"budget {s.budget:g} s allows <= {max(n_budget, 0)}")
    if n_budget < hard and refine and basis_size(hard) <= MAX_CORRIDOR_GRID:
        # plan, do not refuse: the needed grid, solved in a corridor round the reference
        # path only (pfnav.planning.refinement.path_corridor)
        size = basis_size(hard)
        reasons.append(
            f"a uniform grid of {hard} would take {predicted_seconds(s.vehicle, operators, size, via):.3g} s: "
            "refined in a corridor round the reference path"
        )
        return ResolutionChoice(hard, size, float("nan"), tuple(reasons), corridor=True)
    if n_budget < hard:
        needs = ", ".join(hard_why) or "the smallest basis (4 centres a side) needs"
        if refine:
            needs += (
                f" (more than the {MAX_CORRIDOR_GRID:.0e} centres a corridor refinement allows)"
            )
        raise InputError(
            f"--budget {s.budget:g} s allows at most {max(n_budget, 0)} RBF centres along the "
            f"longer side, but {needs} ({predicted_seconds(s.vehicle, operators, basis_size(hard), via):.3g} "
            "s predicted); expected a larger --budget, a larger --goal-radius or an explicit --rbf"
        )
    n = min(want, n_budget)
    size = basis_size(n)
    pred = predicted_seconds(s.vehicle, operators, size, via)
    reasons.append(f"predicted {pred:.3g} s of {s.budget:g} s")
    return ResolutionChoice(n, size, pred, tuple(reasons))
