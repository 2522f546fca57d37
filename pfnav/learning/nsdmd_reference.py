"""The NSDMD reference: the problem as written, in cvxpy (the test oracle, small ``P`` only).

The fast solver is :func:`pfnav.learning.nsdmd.nsdmd`; both return an
:class:`pfnav.learning.nsdmd.NSDMDResult`.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.learning.nsdmd import (
    NSDMDResult,
    check_gram_pair,
    constraint_summary,
    markov_projection,
    nsdmd_objective,
)


def nsdmd_reference(g, a, solver: str = "CLARABEL", **solver_options) -> NSDMDResult:
    """NSDMD written directly in cvxpy: the test oracle (generic; small ``P`` only).

    ``minimise ||G K - A||_F^2  s.t.  K >= 0, K 1 = 1`` (the square has the same minimiser
    and makes it a QP). ``G`` and ``A`` are first scaled by one common factor so that the
    objective of the projected least-squares solution is 1: the minimiser does not change,
    and the solver's absolute tolerances become relative ones (Gram matrices of RBFs have
    entries of order 1e-4, so without it the default tolerances would be met by any K).
    Tolerances default to 1e-10 (Clarabel's gap and feasibility settings).

    Parameters
    ----------
    g, a : array_like, shape (P, P)
    solver : str
        A cvxpy solver name.
    **solver_options
        Passed to ``cvxpy.Problem.solve``.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    g, a = check_gram_pair(g, a)
    p = g.shape[0]
    k_ls = np.linalg.lstsq(g, a, rcond=None)[0]
    f0 = nsdmd_objective(g, a, markov_projection(k_ls)) ** 2
    scale = 1.0 / np.sqrt(max(f0, 1e-300 + 1e-24 * np.sum(a * a)))
    if solver.upper() == "CLARABEL":
        for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            solver_options.setdefault(key, 1e-10)
    gs = sp.csr_matrix(g * scale)  # sparse G keeps the canonicalised problem small
    k = cp.Variable((p, p), nonneg=True)
    problem = cp.Problem(
        cp.Minimize(cp.sum_squares(gs @ k - a * scale)), [cp.sum(k, axis=1) == 1.0]
    )
    try:
        problem.solve(solver=solver, **solver_options)
    except cp.error.SolverError as exc:
        raise InputError(f"solver={solver!r} failed on the NSDMD QP: {exc}") from exc
    status = str(problem.status)
    kval = np.full((p, p), np.nan) if k.value is None else np.asarray(k.value)
    markov, min_entry = constraint_summary(kval)
    stats = problem.solver_stats
    return NSDMDResult(
        K=kval,
        objective=nsdmd_objective(g, a, kval),
        status=status,
        success=status == cp.OPTIMAL,
        n_iter=int(stats.num_iters or 0) if stats is not None else 0,
        seconds=time.perf_counter() - t0,
        markov_residual=markov,
        min_entry=min_entry,
        solver=f"cvxpy-{solver.upper()}",
        support=p * p,
    )
