"""Incremental plans: :func:`replan` updates a plan after a change of the map (a window of
b, of the obstacle mask), the start or the goal, without learning anything again.

What changes and what does not. The operators depend on the vehicle, the basis and the data
only, so a replan reuses the plan's model (:attr:`pfnav.planning.Planner.models_`). The map
enters the chain's program through the ``d2`` weights (cell means of b over the quadrature
nodes), the obstacle cells through the active centres and the collision rows, the goal
through the sink (``free``) and the start through the source ``m``. The program is rebuilt
whole by :func:`pfnav.program.problem.build_problem` (vectorised; about 0.02 s at 100 x 100
centres, against 0.6-0.8 s of a cold solve: rebuilding only the rows a tile touches would
save little of the update's time and is not done).

The solve is what is warm-started: the smallest-gamma MDP from the earlier smallest-gamma
policy (every plan on the policy-iteration path keeps it), and the budgeted
program from the earlier policy with a bracket of the multiplier round the earlier one
(:mod:`pfnav.program.mdp_warm`). Where the multiplier moves far, a warm bracket is no better than
the cold search: a new goal moves the sink, and there every warm start tried was worse than
none (100 x 100 centres, 3 random goals: 72-82 sparse LUs from the earlier policy, the new
smallest-gamma policy or the multiplier alone, against 55 cold), and a new start moves the
multiplier by up to 6x (3 random starts: 70 LUs in the budgeted solve warm, 45 cold). So a
new start warm-starts only the smallest-gamma MDP (9 LUs against 23) and a new goal
neither; both reuse the operators. The search stops on the same duality gap as a cold one, so the
update equals a plan from nothing on the changed task to the solver's tolerance
(``tests/planning/test_update.py``). The budget is the plan's own rule (``--gamma auto``: the
vehicle's factor over the new smallest feasible gamma), recomputed on the new program.

Only plans solved by policy iteration outside a corridor can be updated (their state is
:class:`PlanState`); the resolution is pinned to the plan's basis.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.planning.methods import PlanMethod
from pfnav.planning.task import PlanTask
from pfnav.profiling import StageProfile
from pfnav.program.mdp_warm import WarmStart


@dataclass(frozen=True)
class PlanState:
    """What :func:`replan` starts from, beside the plan's solution (its policy and
    multiplier): the checked task, the resolution and the smallest-gamma policy
    ``(n_blocks, P)`` (:attr:`pfnav.program.budget.BudgetedSolution.min_policy`; None where
    the solve kept none: the update then starts that MDP from the plan's policy)."""

    task: PlanTask
    n_rbf: int
    min_policy: np.ndarray | None = None


class WarmMethod(PlanMethod):
    """A :class:`PlanMethod` on the policy-iteration path whose solve starts from an earlier
    policy (:mod:`pfnav.program.mdp_warm`; ``policy`` / ``min_policy`` None: the budgeted / the
    smallest-gamma solve from nothing, as a plan's);
    ``iterations`` holds the sparse LUs of its last solve (``min_gamma``, ``solve``)."""

    def __init__(self, base: PlanMethod, policy, multiplier: float, min_policy=None):
        self.__dict__.update(base.__dict__)
        if self.via != "policy_iteration":
            raise InputError(
                f"an update of a plan solved by {self.via}; expected a plan solved by policy "
                "iteration (the point robot's default)"
            )
        self.policy, self.multiplier, self.min_policy = policy, float(multiplier), min_policy
        #: the budgeted solve is warm-started (None policy: it starts cold, as a plan's)
        self.warm = policy is not None
        self.iterations = {}

    @staticmethod
    def _on(rates, problem):
        return None if rates is None else rates[:, problem.active]

    def solve(self, problem, gamma_frame, time_factor: float, profile):
        """:meth:`PlanMethod.solve` (the plan's budget rule, loss budgets and solve, one
        code path) started from the earlier policies; records the sparse LUs."""
        warm = None
        if self.policy is not None:
            warm = WarmStart(self._on(self.policy, problem), self.multiplier)
        solved = super().solve(
            problem, gamma_frame, time_factor, profile, warm, self._on(self.min_policy, problem)
        )
        self.iterations = {
            "min_gamma": solved.min_gamma_iterations,
            "solve": int(solved.solution.timings["iterations"]),
        }
        return solved


def _window(window, shape) -> tuple[int, int, int, int]:
    """``(i0, i1, j0, j1)`` checked against the map's ``shape``."""
    try:
        i0, i1, j0, j1 = (int(w) for w in window)
        exact = all(int(w) == w for w in window)
    except (TypeError, ValueError):
        raise InputError(
            f"window {window!r}; expected four cell indices (i0, i1, j0, j1)"
        ) from None
    if not exact or not (0 <= i0 < i1 <= shape[0] and 0 <= j0 < j1 <= shape[1]):
        raise InputError(
            f"window {tuple(window)!r}; expected integers 0 <= i0 < i1 <= {shape[0]} and "
            f"0 <= j0 < j1 <= {shape[1]} (cells of the map, axis 0 along x1)"
        )
    return i0, i1, j0, j1


def _tile(name, tile, shape, dtype=None):
    tile = np.asarray(tile)
    if tile.shape != shape or (dtype is bool and tile.dtype != bool):
        kind = "a boolean array" if dtype is bool else "an array"
        raise InputError(
            f"{name} tile of shape {tile.shape} and dtype {tile.dtype}; expected {kind} of "
            f"the window's shape {shape}"
        )
    return tile


def changed_task(
    task: PlanTask, window=None, values=None, obstacle_mask=None, start=None, goal=None,
    start_heading=None,
):  # fmt: skip
    """The task after the change and a list of what changed (text).

    ``values`` / ``obstacle_mask``: the new b / mask on the cells of ``window`` (shape
    ``(i1 - i0, j1 - j0)``); ``start`` / ``goal``: new points; ``start_heading``: the car's
    new start heading (degrees; with ``start`` only). Raises :class:`InputError` for a bad
    window or tile, and when nothing is given to change.
    """
    new_values, mask, changed = task.values, task.obstacle_mask, []
    if (values is not None or obstacle_mask is not None) and window is None:
        raise InputError(
            "a tile of values or of the obstacle mask without a window; expected window=(i0, i1, j0, j1)"
        )
    if window is not None:
        i0, i1, j0, j1 = _window(window, task.values.shape)
        cells, shape = f"cells [{i0}:{i1}, {j0}:{j1}]", (i1 - i0, j1 - j0)
        if values is None and obstacle_mask is None:
            raise InputError(
                f"window {cells} without values or obstacle_mask; expected a tile to change"
            )
        if values is not None:
            new_values = task.values.copy()
            new_values[i0:i1, j0:j1] = _tile("values", values, shape)
            changed.append(f"b on {cells}")
        if obstacle_mask is not None:
            tile = _tile("obstacle mask", obstacle_mask, shape, bool)
            mask = np.zeros(task.values.shape, bool) if mask is None else mask.copy()
            before = mask[i0:i1, j0:j1].copy()
            mask[i0:i1, j0:j1] = tile
            added, removed = int((tile & ~before).sum()), int((before & ~tile).sum())
            changed.append(f"obstacle mask on {cells} (+{added} / -{removed} cells)")
    if start_heading is not None and start is None:
        raise InputError(
            f"start heading {start_heading!r} without a start; expected start=(x, y) with it"
        )
    heading = task.start_heading if start_heading is None else start_heading
    new_start = task.start if start is None else start
    new_goal = task.goal if goal is None else goal
    for name, point in (("start", start), ("goal", goal)):
        if point is not None:
            p = np.asarray(point, dtype=float)
            changed.append(f"{name} ({', '.join(f'{x:g}' for x in p.ravel())})")
    if not changed:
        raise InputError(
            "an update with nothing to change; expected values, obstacle_mask, start or goal"
        )
    out = PlanTask.make(
        new_values, task.extent, new_start, new_goal, task.obstacles, mask, task.mask_label,
        heading, task.goal_heading,
    )  # fmt: skip
    return out, changed


def replan(planner, plan, *, window=None, values=None, obstacle_mask=None, start=None,
           goal=None, start_heading=None, log=None, profile: StageProfile | None = None):  # fmt: skip
    """The plan after a change (:func:`changed_task`), warm-started from ``plan``.

    Returns a new :class:`pfnav.planning.TerrainPlan` (certified as a plan from nothing: the
    duality gap, the smallest feasible gamma) whose ``updates`` end with this one's record:
    ``changed``, ``seconds`` (the update's, and per stage), ``iterations`` (sparse LUs of
    the smallest-gamma MDP and of the budgeted solve) and the multiplier before and after.
    """
    state = plan.state
    if not isinstance(state, PlanState) or plan.solution.policy is None:
        raise InputError(
            "this plan cannot be updated (it keeps no policy-iteration state); expected a plan "
            "of Planner.plan solved by policy iteration, outside a corridor"
        )
    t0 = time.perf_counter()
    say, profile = log or (lambda msg: None), profile or StageProfile()
    task, changed = changed_task(
        state.task, window, values, obstacle_mask, start, goal, start_heading
    )
    say(f"update: {'; '.join(changed)}")
    pinned = type(planner)(  # a Planner like the caller's, pinned to the plan's resolution
        dataclasses.replace(
            planner.settings, n_rbf=state.n_rbf, goal_radius=plan.goal_radius,
            start_radius=plan.start_radius,
        )
    )._share(planner)  # fmt: skip
    multiplier = float(plan.certificate["multiplier"])
    made = []

    policy = plan.solution.policy
    min_policy = plan.solution.policy if state.min_policy is None else state.min_policy
    if start is not None or goal is not None:  # the multiplier moves far: see the docstring
        policy = None
    if goal is not None:  # a new sink: the earlier policies are a worse start than none
        min_policy = None

    def warm(method):
        made.append(WarmMethod(method, policy, multiplier, min_policy))
        return made[-1]

    new = pinned.run(task, say, profile, method_hook=warm)
    planner.model_ = pinned.model_
    seconds = time.perf_counter() - t0
    its = made[-1].iterations
    record = {
        "changed": changed,
        "seconds": seconds,
        "seconds_per_stage": {k: v["seconds"] for k, v in profile.summary().items()},
        "iterations": dict(its),
        "warm_start": made[-1].warm,
        "multiplier": {"before": multiplier, "after": float(new.certificate["multiplier"])},
    }
    say(
        f"update: certified plan in {seconds:.2f} s ({its['min_gamma']} + {its['solve']} "
        f"sparse LUs, {'warm-started' if made[-1].warm else 'the budgeted solve cold'}, gap "
        f"{new.certificate['gap']:.2g})"
    )
    return dataclasses.replace(new, updates=(*plan.updates, record))
