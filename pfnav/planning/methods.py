"""How a plan learns and solves (:class:`PlanMethod`): an operator backend of
:mod:`pfnav.learning.backends` and a solve path of :mod:`pfnav.program.problem`, chosen from the settings.

Solve path (``settings.solve_via``, :func:`solve_path`): ``"auto"`` takes policy iteration
(:mod:`pfnav.program.mdp`) wherever the plan is a Markov decision problem (the chain, the
forward-only car's with its charged lost mass too) and Clarabel otherwise;
``solve_via: policy_iteration`` solves the same; the summary names the
one used. The budget is :class:`pfnav.program.budget.Budget`: ``--gamma auto`` is the vehicle's
factor over the smallest feasible gamma.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pfnav.errors import InputError
from pfnav.learning import backends
from pfnav.planning.settings import LOSS_PENALTIES, PlanSettings
from pfnav.planning.vehicles import VEHICLES
from pfnav.program.budget import Budget, solve_budgeted
from pfnav.program.gamma_row import TIME_WEIGHT
from pfnav.program.problem import NavigationProblem, build_problem, initial_coefficients

#: estimator option of pfnav.learning.backends -> the PlanSettings field that holds it
ESTIMATOR_SETTINGS = {
    "regularization": "regularization",
    "drop_tolerance": "drop_tolerance",
    "bandwidth": "chain_bandwidth",
    "stencil": "chain_stencil",
}
LABELS = {"ansdmd": "A-NSDMD", "edmd": "EDMD", "nsdmd": "NSDMD", "upwind": "upwind Markov chain"}
#: Clarabel's feasibility tolerance on the chain's program (its default 1e-8 stalls there)
CHAIN_CONIC_OPTIONS = {"tol_feas": 1e-7}


def frame_noise(settings, vehicle):
    """``settings.noise`` in the planning frame per coordinate (None without noise):
    positions ``y = scale x`` and time ``tau = scale speed t`` give ``s sqrt(scale / speed)``,
    the car's heading ``s / sqrt(scale speed)``."""
    if not settings.noise > 0:
        return None
    f = vehicle.frame
    position = settings.noise * np.sqrt(f.scale / f.speed)
    if vehicle.name == "dubins":
        return np.array([position, position, settings.noise / np.sqrt(f.scale * f.speed)])
    return np.array([position, position])


def solve_path(settings, galerkin: bool) -> str:
    """``settings.solve_via``, or for ``"auto"`` policy iteration where the program is an MDP
    (a chain model, the forward-only car's too) and ``"conic"`` otherwise."""
    via = settings.solve_via
    if via == "auto":
        return "conic" if galerkin else "policy_iteration"
    if via == "policy_iteration" and galerkin:
        raise InputError(
            "--solve-via policy_iteration for a program that is not a Markov decision problem "
            "(a Galerkin model); expected --solve-via auto or conic"
        )
    return via


class PlanMethod:
    """One operator backend and the program of :mod:`pfnav.program.problem` under a budget.

    A Galerkin model's h0 is fitted non-negatively on the few functions around the start
    (:func:`local_nonnegative_fit`); the chain's is h0's cell masses already. The
    forward-only car's chain loses a little mass however it steers: it gets loss budgets
    (``settings.loss_budget``) and no no-approach rows.

    Parameters
    ----------
    method : str           a name of :data:`pfnav.learning.backends.BACKENDS`
    settings : PlanSettings
    vehicle : a vehicle of :data:`pfnav.planning.vehicles.VEHICLES`
    """

    def __init__(self, method: str, settings, vehicle):
        if method not in backends.BACKENDS:
            raise InputError(f"--operators {method!r}; expected one of {sorted(backends.BACKENDS)}")
        if vehicle.name == "dubins" and method != "upwind":
            raise InputError(
                f"--operators {method} for --vehicle dubins; expected upwind (with the paper's "
                "Galerkin generators only 101 of 200 cars reached the target in Example 2)"
            )
        self.method, self.s, self.vehicle = method, settings, vehicle
        self.galerkin = method != "upwind"
        self.forward_only = vehicle.curvature() is not None
        #: the plan knows process noise or bounds the collision probability (issue 22)
        self.noisy = settings.noise > 0 or settings.collision_probability is not None
        if self.noisy and self.galerkin:
            raise InputError(
                f"--noise / --collision-probability with --operators {method}; expected "
                "--operators upwind (the chain counts the mass absorbed by the obstacles)"
            )
        if settings.noise > 0 and settings.gamma == "auto":
            raise InputError(
                f"--noise {settings.noise:g} with --gamma auto; expected a number --gamma G "
                "(b x seconds): under noise the chain loses mass across the faces, and the "
                "smallest E[int b dt] of a program that may lose it is that of losing it at once"
            )
        self._resolve_gamma_row()
        self.via = solve_path(settings, self.galerkin)
        #: a grid too fine for the budget can be solved in a corridor (the point on the MDP
        #: path: the corridor's walls need a zero collision budget and no obstacle rows)
        self.refinable = (
            vehicle.name == "point" and self.via == "policy_iteration" and not self.noisy
        )

    def _resolve_gamma_row(self) -> None:
        """Resolve ``--gamma-per auto`` (the vehicle's row, :attr:`gamma_per`) and refuse
        ``--gamma-per distance`` where the row is not linear in the program's fluxes or
        does not predict the closed loop."""
        per = self.s.gamma_per
        #: what the gamma row charges ('time' or 'distance')
        self.gamma_per = self.vehicle.default_gamma_per if per == "auto" else per
        if self.gamma_per == "time" and self.s.time_weight != TIME_WEIGHT:
            raise InputError(
                f"--time-weight {self.s.time_weight:g} with the time row; expected "
                "--gamma-per distance (the time row charges E[∫ b dt] alone)"
            )
        if self.gamma_per != "distance":
            return
        if self.vehicle.name != "dubins":
            raise InputError(
                f"--gamma-per distance with --vehicle {self.vehicle.name}; expected --vehicle "
                "dubins or --gamma-per time (the point's path length |u|_2 dt is not linear "
                "in its rates; at full speed its time row is ∫ b ds / --speed already)"
            )
        if self.noisy:
            raise InputError(
                "--gamma-per distance with --noise / --collision-probability; expected "
                "--gamma-per time (the row charges the distance of the speed control only, "
                "not the noise's, and a noisy path's length grows without bound as dt shrinks)"
            )

    def label(self) -> str:
        return LABELS.get(self.method, self.method)

    def fit(self, basis, data):
        """The operator model of the data on ``basis``."""
        keys = backends.backend(self.method).keys
        options = {
            k: getattr(self.s, ESTIMATOR_SETTINGS[k]) for k in keys if k in ESTIMATOR_SETTINGS
        }
        return backends.make_estimator(self.method, basis, **options).fit(data).fetch_model()

    def program_keys(self) -> dict:
        """The keys of :func:`pfnav.program.problem.build_problem` the method sets."""
        s, fwd = self.s, self.forward_only
        if self.noisy:
            return self._noisy_keys()
        keys = dict(
            collision_budget=s.loss_budget if fwd else 0.0,
            leak_budget=s.loss_budget if fwd else 0.0,
            loss_penalty=self.loss_penalty() if fwd else 0.0,
            # on the MDP path one layer: its rows are implied by the removed fluxes
            boundary_layers=0 if fwd else min(int(s.boundary_layers), self._layer_cap()),
            # obstacle rows are a setting of the chain; the paper's program has none
            # (measured with them on A-NSDMD: the plan of tests/cli/test_cli.py's walled map
            # stalled at the wall); on the MDP path none: a zero collision budget already
            # removes every move into an obstacle, and rows towards one can bind
            obstacle_layers=0
            if fwd or self.galerkin or self.via == "policy_iteration"
            else int(s.obstacle_layers),
            speed_bound=None if self.galerkin else self.vehicle.speed_bound(),
            initial_fit="projection" if self.galerkin else None,
        )
        return {**keys, **self.gamma_row_keys()}

    def loss_penalty(self) -> float:
        """``settings.loss_penalty``, or where None :data:`LOSS_PENALTIES`' (noise first)."""
        if self.s.loss_penalty is not None:
            return float(self.s.loss_penalty)
        return LOSS_PENALTIES["noise" if self.noisy else "forward_only"]

    def gamma_row_keys(self) -> dict:
        """The gamma row's keys of :func:`pfnav.program.problem.build_problem`
        (``--gamma-per``, ``--time-weight``): none for ``time``, the program's default row,
        so that a plan and the pipeline's configs (:func:`pipeline_defaults`) stay as they
        were. Per distance no ``reference_speed``: the program's default, the speed's
        control bound, is the car's top speed, 1 in the planning frame (``--speed`` in file
        units per second), so that the row stays in b x seconds through ``time_factor``."""
        if self.gamma_per == "time":
            return {}
        return {"traversability_per": self.gamma_per, "time_weight": float(self.s.time_weight)}

    def _noisy_keys(self) -> dict:
        """The noise-aware program (:mod:`pfnav.program.mdp_losses`): the diffusion of ``--noise`` in
        the frame, ``P(hit) <= --collision-probability`` (none: 1), exits counted and
        charged with collisions, no no-approach rows (the noise pushes across them)."""
        s = self.s
        eps = s.collision_probability
        return dict(
            noise=self.frame_noise(),
            collision_budget=1.0 if eps is None else float(eps),
            leak_budget=1.0,
            loss_penalty=self.loss_penalty(),
            boundary_layers=0,
            obstacle_layers=0,
            speed_bound=self.vehicle.speed_bound(),
            initial_fit=None,
        )

    def frame_noise(self):
        """``--noise`` in the planning frame (:func:`frame_noise`)."""
        return frame_noise(self.s, self.vehicle)

    def _layer_cap(self) -> int:
        return 1 if self.via == "policy_iteration" else 10**9

    def build(self, basis, model, kw: dict, quad: int) -> NavigationProblem:
        """The program (no gamma row yet)."""
        problem = build_problem(basis, model, gamma=None, **kw, **self.program_keys())
        if self.galerkin:  # the projection of a small start disc rings: fit it non-negatively
            problem = dataclasses.replace(
                problem, m=local_nonnegative_fit(problem, basis, kw, quad)
            )
        return problem

    def solver_options(self) -> dict | None:
        if self.via == "policy_iteration":
            return {"via": "policy_iteration"}
        return None if self.galerkin else dict(CHAIN_CONIC_OPTIONS)

    def solve(self, problem, gamma_frame, time_factor: float, profile, warm=None, min_start=None):
        """Solve under ``--gamma`` (``gamma_frame``: frame units, or None for ``auto``);
        ``warm`` / ``min_start``: an earlier solve's policies to start from
        (:func:`pfnav.program.budget.solve_budgeted`, the policy-iteration path).

        Returns a :class:`pfnav.program.budget.BudgetedSolution` (frame units); raises
        :class:`InfeasibleProblemError` with status ``"infeasible"`` when no gamma is
        feasible (:func:`pfnav.program.budget.infeasible_at_any_gamma`).
        """
        factor = self.s.gamma_factor or self.vehicle.default_gamma_factor
        # the noise-aware program states its own budgets (P(hit) <= eps, exits counted).
        # The forward-only car's loss budgets are relative on both solve paths: on the conic
        # path with fixed budgets the smallest-gamma LP spends both of them (losing mass at
        # once is the cheapest E[int b dt]), so at 1.01 x that gamma the gamma row and both
        # loss rows are all but tight, the feasible set has almost no interior and Clarabel
        # stalls at a primal residual ~5e-7 ('optimal_inaccurate' on 4 of 5 hill maps, issue
        # 21); with the relative budgets only the gamma row binds (57 iterations there)
        loss = self.s.loss_budget if self.forward_only and not self.noisy else None
        if gamma_frame is None:
            budget = Budget(over_min=factor, loss_over_min=loss)
        else:
            budget = Budget(gamma=gamma_frame, loss_over_min=loss)
        return solve_budgeted(
            problem,
            budget,
            self.s.solver,
            self.solver_options(),
            profile,
            with_minimum=True,
            units=(time_factor, ", b x seconds"),
            warm=warm,
            min_start=min_start,
        )


def local_nonnegative_fit(problem: NavigationProblem, basis, kw: dict, quad: int) -> np.ndarray:
    """Non-negative least-squares coefficients of h0 (``initial_fit="nonnegative"`` of
    :func:`pfnav.program.problem.initial_coefficients`), computed on the few basis functions whose
    support meets the small start disc and the quadrature nodes they cover.

    Exact up to the basis cut-off: a function that does not meet ``supp h0`` only adds
    error where it is positive, so its optimal coefficient is 0. On the DEM (30 x 28 RBFs,
    54k nodes) this takes milliseconds instead of about 12 s for the fit over every node.
    """
    nodes, volume = basis.quadrature(quad)
    target, sink_margin = kw["target"], kw["sink_margin"]
    nodes = nodes[~target.contains(nodes, margin=sink_margin)]
    h = kw["initial"](nodes)
    reach = basis.cutoff * float(basis.sigma.max())
    centres = basis.centres[problem.free]
    support = nodes[h > 0]
    lo, hi = support.min(axis=0) - reach, support.max(axis=0) + reach
    near = np.flatnonzero(np.all((centres >= lo) & (centres <= hi), axis=1))
    lo2, hi2 = lo - reach, hi + reach
    local = np.all((nodes >= lo2) & (nodes <= hi2), axis=1)
    h_local = h[local] / (h.sum() * volume)  # unit mass on X1, as build_problem normalises
    psi = basis.evaluate(nodes[local])[:, problem.free[near]].tocsc()
    m = np.zeros(problem.free.size)
    m[near] = initial_coefficients(psi, h_local, volume, "nonnegative")
    return m


#: the generic pipeline's vehicle kinds (:mod:`pfnav.workflow.random_scenarios`) -> the
#: planning core's
PIPELINE_VEHICLES = {"single_integrator": "point", "dubins": "dubins"}


def pipeline_defaults(kind: str, curvature=None) -> dict:
    """The planning core's solve of a vehicle (``pfnav plan`` with its defaults: the upwind
    chain, ``--gamma auto``, no noise) as the generic pipeline's config keys, so that a
    pipeline experiment (the random-scenario suite) runs what ``pfnav plan`` runs.

    Parameters
    ----------
    kind : {"single_integrator", "dubins"}
        The pipeline's ``dynamics.kind``.
    curvature : float or None
        The pipeline's ``program.curvature`` (``C`` of ``C |u2| <= u1``, in the pipeline's
        own units, which the pipeline config keeps): the forward-only car (``pfnav plan
        --vehicle dubins --turning-radius R``; its keys do not depend on ``R``). None: the
        Dubins car backs up (``--reverse``).

    Returns
    -------
    dict
        ``{"program": {gamma, gamma_over_min, solver_options, boundary_layers,
        obstacle_layers, collision_budget, leak_budget, loss_penalty}, "simulation":
        {"feedback"}}``: the vehicle's budget factor (:mod:`pfnav.planning.vehicles`), the
        solve path and layers of :class:`PlanMethod`, and the feedback ``auto`` resolves to;
        the gamma row's keys of :meth:`PlanMethod.gamma_row_keys` (none: the core's default
        row, ``--gamma-per time``, is the program's); the forward-only car's relative loss
        budgets (``loss_budget_over_min``, :class:`pfnav.program.budget.Budget`).
    """
    if kind not in PIPELINE_VEHICLES:
        raise InputError(f"vehicle kind {kind!r}; expected one of {sorted(PIPELINE_VEHICLES)}")
    name = PIPELINE_VEHICLES[kind]
    forward = curvature is not None
    if forward and name != "dubins":
        raise InputError(
            f"curvature {curvature!r} for vehicle kind {kind!r}; expected none (a curvature "
            "limit is the Dubins car's)"
        )
    # forward only without a turning radius: the program keys are the same for any radius,
    # and the frame (which turns a radius into the core's units) is not needed
    settings = PlanSettings(vehicle=name, reverse=name == "dubins" and not forward)
    vehicle = VEHICLES[name](settings, None)
    method = PlanMethod("upwind", settings, vehicle)
    keys = method.program_keys()
    program = {"gamma": None, "gamma_over_min": float(vehicle.default_gamma_factor)}
    program["solver_options"] = method.solver_options()
    program.update(
        {
            k: keys[k]
            for k in (
                "boundary_layers",
                "obstacle_layers",
                "collision_budget",
                "leak_budget",
                "loss_penalty",
            )
        }
    )
    if method.forward_only:  # as PlanMethod.solve: budgets relative to the smallest gamma's
        program["loss_budget_over_min"] = float(settings.loss_budget)
    program.update(method.gamma_row_keys())  # none: the core's default row is the program's
    feedback = "value" if method.via == "policy_iteration" else "ratio"
    return {"program": program, "simulation": {"feedback": feedback}}
