"""The small Dubins-car scene of the car's program tests (test_mdp_car, test_gamma_row):
a 6 x 6 m box, 7 x 7 x 8 centres of the upwind chain, two hills, one obstacle disc; the
exact smallest gamma of its LP by HiGHS's simplex; and a program solved on both paths."""

import dataclasses

import numpy as np
from scipy.optimize import linprog

from pfnav.learning.backends import make_estimator
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.program.conic import conic_program
from pfnav.program.problem import build_problem
from pfnav.program.solve import solve
from pfnav.world.dynamics import DubinsCar, generate_snapshots
from pfnav.world.sets import Box, Disc, initial_density
from pfnav.world.terrain import GaussianHills, ZeroOnTarget

DOMAIN = Box([-3, -3, -np.pi], [3, 3, np.pi], periodic=(2,))
TARGET = Disc((-2.0, -2.0), 0.6)
CLARABEL = {"tol_feas": 1e-9, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}


def car_chain():
    """``(basis, model)``: the upwind chain of 6000 snapshots, 1 m apart, 8 headings."""
    data = generate_snapshots(DubinsCar(), DOMAIN, 6000, 0.01, seed=0)
    basis = GaussianRBFGrid(DOMAIN, (7, 7, 8))
    return basis, make_estimator("upwind", basis).fit(data).fetch_model()


def car_problem(chain, **kw):
    """The scene's program on ``chain`` (:func:`car_chain`), ``kw`` overriding its settings."""
    basis, model = chain
    hills = GaussianHills(((1.0, -1.5), (-1.5, 1.0)), (1.0, 0.8), (0.8, 0.8), (-3, 3, -3, 3))
    args = dict(
        initial=initial_density([Disc((1.0, 1.0), 0.6)]),
        target=TARGET,
        obstacles=[Disc((-0.5, -0.5), 0.4)],
        traversability=ZeroOnTarget(hills, TARGET, 0.3),
        gamma=None,
        control_bound=[3.0, 3.0],
        obstacle_margin=0.3,
    )
    args.update(kw)
    return build_problem(basis, model, **args)


def lp_minimum_gamma(pr) -> float:
    """The smallest gamma by HiGHS's simplex (an exact vertex; the program's LP has no cone
    without a speed bound): the oracle of both paths' smallest gamma."""
    prog = conic_program(pr, None, objective="traversability")
    assert not prog.socs
    A, nz = prog.A.tocsr(), prog.n_zero
    res = linprog(
        prog.q,
        A_ub=A[nz:],
        b_ub=prog.b[nz:],
        A_eq=A[:nz],
        b_eq=prog.b[:nz],
        bounds=(None, None),
        method="highs",
        # HiGHS's default feasibility tolerances (1e-7) let its vertex violate rows by up to
        # 1e-7 and undercut the optimum by ~6e-7 relative on some machines' arithmetic
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    assert res.status == 0
    return float(res.fun)


def both_paths(free, tightness):
    """``(problem, Clarabel's solution, policy iteration's)`` of ``free`` with gamma =
    ``tightness`` x its LP's smallest gamma (None: no gamma row)."""
    pr = free
    if tightness is not None:
        pr = dataclasses.replace(free, gamma=tightness * lp_minimum_gamma(free))
    return pr, solve(pr, via="conic", solver_options=CLARABEL), solve(pr, via="policy_iteration")
