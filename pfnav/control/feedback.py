"""Feedback laws read off a solved program (FORMULATION.md section 5).

Three laws, one call signature (``u = law(x)``, ``(N, n) -> (N, m)``): :class:`DensityFeedback`
(the paper's ratio of flux and density, and the authors' coefficient form),
:class:`ValueFeedback` (a one-step look-ahead on the value function of policy iteration)
and :func:`policy_feedback` (the policy of policy iteration, interpolated between the
centres: defined at every centre the policy is, on the density's support or not).
:data:`FEEDBACKS` names them; :func:`feedback_for` builds the one a solution supports.

``ratio`` (the paper's): ``u(x) = Psi(x)^T w / Psi(x)^T v``. Since it is a convex
combination of the ratios ``w_k / v_k`` with weights ``psi_k(x) v_k``, ``|u_j| <= L_j``
holds wherever ``Psi(x)^T v > 0``. Where ``Psi(x)^T v`` is 0 (beyond every function's
cut-off, or only on blocked functions) the law is undefined; it returns ``u = 0`` there and
counts the evaluations in ``n_undefined``.

``coefficient`` (the authors' code): ``u(x) = sum_k (w_k / v_k) psi_k(x)``, with
``w_k / v_k = 0`` where ``v_k = 0``. It carries no bound guarantee (sum_k psi_k can
exceed 1).

Evaluation (``evaluation``): ``"stencil"`` (the default) sums over the stencil of centres
within the basis' cutoff of each point with dense arrays of shape ``(N, stencil)``;
``"sparse"`` builds the sparse ``Psi(x)`` (:meth:`GaussianRBFGrid.evaluate`) and multiplies.
Both compute the same sums (the same terms, the same cutoff); the stencil form avoids
building a sparse matrix at every call of the closed loop, which cost 9.9 of 17 s of the
simulate stage at 10^4 centres (20 trajectories; the stage went from 8.4 to 2.4 s CPU).
The stencil is the cutoff's box less the corners no point can bring within the cutoff
(:class:`StencilWeights`; 81 of 125 centres on the Dubins basis). Example 2's closed loop
(200 cars, 2 592 centres, 8 000 calls) takes 4.6 CPU s against 11.6 s with the previous
stencil form (best of 3 on the loaded machine; per call 0.22 against 0.40 ms for 1 point,
1.5 against 2.1 ms for 200); its trajectories move by at most 1e-14 (round-off: the
dropped terms are exact zeros, only the order of the sum changes).
tests/control/test_closed_loop.py checks the stencil against the sparse evaluation and a
brute-force sum over every centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.world.sets import as_points

FORMS = ("ratio", "coefficient")
EVALUATIONS = ("stencil", "sparse")
#: the feedback laws of a solved program (``"auto"``: ``value`` where the solution carries a
#: value function, ``ratio`` otherwise; :func:`feedback_for`)
FEEDBACKS = ("ratio", "coefficient", "value", "policy")


class StencilWeights:
    """``psi_k(x)`` on the stencil of centres around each point, as dense arrays.

    For points ``x`` of shape ``(N, n)``, :meth:`__call__` returns ``(index, weight)`` of
    shape ``(N, S)``: the flat indices of the ``S`` centres of the stencil around each
    point (clipped into the grid where it sticks out; periodic coordinates wrap) and
    ``psi_k(x)``, 0 for a centre outside the grid or beyond the cutoff, so that
    ``(weight * v[index]).sum(1)`` is ``Psi(x) v`` with the terms :meth:`evaluate` sums.

    The stencil is the box of offsets ``o`` in ``[-h, h]^n`` around the nearest centre
    (``h = ceil(cutoff sigma_factor)``) less the offsets that are beyond the cutoff
    wherever the point lies in its cell: the point is within half a spacing of the
    nearest centre on each axis, so offset ``o`` is at least ``sum_i ((|o_i| - 1/2)_+
    d_i / sigma_i)^2`` away (squared, in sigma units), and an offset whose bound exceeds
    ``cutoff^2`` (with a relative margin of 1e-9 against rounding) always has weight 0.
    The Dubins basis (sigma = d/2, cutoff 4) keeps 81 of the 125 offsets, a 2-D one 21 of
    25. The pieces of each axis, shape ``(N, 2 h + 1)`` (flat index parts ``idx_i *
    stride_i``, squared distances ``z_i^2``), are gathered into ``(N, S)`` and summed. A
    centre outside a non-periodic axis gets the finite distance ``cutoff^2 + 1`` on that
    axis instead of ``inf``: it fails the cutoff test all the same, and ``exp`` of finite
    numbers is several times faster than ``exp(-inf)`` (numpy's special-value path).
    Masking by multiplying with the boolean cutoff test, not ``np.where``, leaves every
    weight within the cutoff ``exp(-r^2 / 2)`` exactly.
    """

    def __init__(self, basis: GaussianRBFGrid):
        self.basis = basis
        # the half-width ceil(cutoff sigma_i / d_i) = ceil(cutoff sigma_factor) is the same
        # on every axis, so the per-axis pieces stack into arrays of shape (N, n, 2 h + 1)
        half = np.ceil(basis.cutoff * basis.sigma / basis.spacing).astype(int)
        if np.any(half != half[0]):
            raise InputError(f"stencil half-widths {half.tolist()}; expected one per basis")
        self.offsets = np.arange(-half[0], half[0] + 1)
        dim = basis.dim
        self.first = np.array([axis[0] for axis in basis.axes])[:, None]
        self.spacing = basis.spacing[:, None]
        self.sigma = basis.sigma[:, None]
        self.n_centres = np.array(basis.shape)[:, None]
        periodic = np.isin(np.arange(dim), basis.periodic)[:, None]
        self.periodic = periodic
        self.bounded = ~periodic
        # row-major strides of the flat centre index
        self.strides = np.array([int(np.prod(basis.shape[i + 1 :])) for i in range(dim)])[:, None]
        self.cutoff2 = basis.cutoff**2
        self.outside = self.cutoff2 + 1.0  # squared distance of a centre off the grid
        box = np.stack(np.meshgrid(*[self.offsets] * dim, indexing="ij"), -1).reshape(-1, dim)
        nearest = np.maximum(np.abs(box) - 0.5, 0.0) * (basis.spacing / basis.sigma)
        reachable = (nearest**2).sum(axis=1) <= self.cutoff2 * (1.0 + 1e-9)
        #: per axis, the column of the (N, 2 h + 1) piece of each stencil entry, shape (S,)
        self.columns = [np.ascontiguousarray(box[reachable, i] + half[0]) for i in range(dim)]

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = x[:, :, None]
        idx = np.rint((x - self.first) / self.spacing).astype(np.int64) + self.offsets
        z2 = ((x - (self.first + idx * self.spacing)) / self.sigma) ** 2
        z2[self.bounded & ((idx < 0) | (idx >= self.n_centres))] = self.outside
        clipped = np.minimum(np.maximum(idx, 0), self.n_centres - 1)
        part = np.where(self.periodic, idx % self.n_centres, clipped) * self.strides
        flat = r2 = None
        for i, column in enumerate(self.columns):
            p, z = part[:, i][:, column], z2[:, i][:, column]
            flat = p if flat is None else flat + p
            r2 = z if r2 is None else r2 + z
        weight = np.exp(-0.5 * r2)
        weight *= r2 <= self.cutoff2
        return flat, weight


class DensityFeedback:
    """``u = k(x)`` from density and flux coefficients.

    Parameters
    ----------
    basis : GaussianRBFGrid
    v : ndarray, shape (P,)
    w : ndarray, shape (m, P)
    form : {"ratio", "coefficient"}
    evaluation : {"stencil", "sparse"}
        How ``Psi(x)`` is summed (module docstring); the same numbers either way.
    """

    def __init__(
        self, basis: GaussianRBFGrid, v, w, form: str = "ratio", evaluation: str = "stencil"
    ):
        if form not in FORMS:
            raise InputError(f"feedback form {form!r}; expected one of {FORMS}")
        if evaluation not in EVALUATIONS:
            raise InputError(f"feedback evaluation {evaluation!r}; expected one of {EVALUATIONS}")
        v = np.asarray(v, dtype=float)
        w = np.atleast_2d(np.asarray(w, dtype=float))
        if v.shape != (basis.size,) or w.shape[1] != basis.size:
            raise InputError(
                f"v has shape {v.shape} and w {w.shape}; expected ({basis.size},) and (m, {basis.size})"
            )
        self.basis = basis
        self.v = v
        self.w = w
        self.form = form
        self.evaluation = evaluation
        self.n_undefined = 0
        self._stencil = StencilWeights(basis) if evaluation == "stencil" else None
        if form == "coefficient":
            with np.errstate(divide="ignore", invalid="ignore"):
                self._gain = np.where(v > 1e-12 * v.max(), w / v, 0.0)
        # the gathered columns (w_1..w_m, v; or the gains), each contiguous
        columns = self._gain if form == "coefficient" else np.vstack([self.w, self.v])
        self._columns = tuple(np.ascontiguousarray(c) for c in columns)

    @property
    def control_dim(self) -> int:
        return self.w.shape[0]

    def __call__(self, x) -> np.ndarray:
        """Controls, shape ``(N, m)``, at states ``x`` of shape ``(N, n)``."""
        if self._stencil is not None:
            x = as_points(x, self.basis.dim, "points")
            index, weight = self._stencil(x)
            # one column at a time: 1-d gathers are cheaper than one (N, S, m + 1) gather
            sums = np.empty((x.shape[0], len(self._columns)))
            for j, col in enumerate(self._columns):
                sums[:, j] = (weight * col[index]).sum(axis=1)
            if self.form == "coefficient":
                return sums
            num, den = sums[:, :-1], sums[:, -1]
        else:
            psi = self.basis.evaluate(x)
            if self.form == "coefficient":
                return np.asarray(psi @ self._gain.T)
            num = np.asarray(psi @ self.w.T)
            den = np.asarray(psi @ self.v)
        defined = den > 0
        n_undefined = int(np.count_nonzero(~defined))
        if n_undefined == 0:  # the usual case: no masked copies
            return num / den[:, None]
        self.n_undefined += n_undefined
        u = np.zeros_like(num)
        u[defined] = num[defined] / den[defined, None]
        return u

    def density(self, x) -> np.ndarray:
        """``rho(x) = Psi(x)^T v``, shape ``(N,)``."""
        return np.asarray(self.basis.evaluate(x) @ self.v)


class GridValues:
    """Multilinear interpolation of values at a basis' centres (its regular grid).

    Periodic coordinates wrap; a point beyond a non-periodic face gets ``outside``.

    Parameters
    ----------
    basis : GaussianRBFGrid
    values : ndarray, shape (P,)     finite values at the centres
    outside : float
    """

    def __init__(self, basis: GaussianRBFGrid, values, outside: float):
        values = np.asarray(values, dtype=float)
        if values.shape != (basis.size,) or not np.all(np.isfinite(values)):
            raise InputError(
                f"centre values of shape {values.shape}; expected ({basis.size},) finite values"
            )
        self.shape = tuple(basis.shape)
        self.lower = np.array([ax[0] for ax in basis.axes])
        self.spacing = np.asarray(basis.spacing, dtype=float)
        self.periodic = tuple(basis.periodic)
        self.flat = np.ascontiguousarray(values)
        self.strides = np.cumprod((1,) + self.shape[::-1])[:-1][::-1]
        self.outside = float(outside)

    def __call__(self, x) -> np.ndarray:
        """Values at points ``x`` of shape ``(N, n)``, shape ``(N,)``."""
        t = (np.asarray(x, dtype=float) - self.lower) / self.spacing
        beyond = np.zeros(t.shape[0], dtype=bool)
        lows, highs, fracs = [], [], []
        for i, n in enumerate(self.shape):
            ti = t[:, i]
            if i in self.periodic:
                base = np.floor(ti)
                i0 = base.astype(int) % n
                i1 = (i0 + 1) % n
                f = ti - base
            else:
                beyond |= (ti < -1e-9) | (ti > n - 1 + 1e-9)
                ti = np.clip(ti, 0.0, n - 1)
                i0 = np.minimum(np.floor(ti).astype(int), n - 2)
                i1 = i0 + 1
                f = ti - i0
            lows.append(i0 * self.strides[i])
            highs.append(i1 * self.strides[i])
            fracs.append(f)
        out = np.zeros(t.shape[0])
        for corner in range(2 ** len(self.shape)):
            index = np.zeros(t.shape[0], dtype=int)
            weight = np.ones(t.shape[0])
            for i in range(len(self.shape)):
                if corner >> i & 1:
                    index += highs[i]
                    weight *= fracs[i]
                else:
                    index += lows[i]
                    weight *= 1.0 - fracs[i]
            out += weight * self.flat[index]
        out[beyond] = self.outside
        return out


def candidate_controls(
    control_bound,
    speed_bound: float | None = None,
    curvature: float | None = None,
    n_directions: int = 32,
    n_levels: int = 4,
) -> np.ndarray:
    """The controls :class:`ValueFeedback` chooses among, shape ``(C, m)``.

    Two controls. Without ``curvature`` (the point robot): ``n_directions`` directions at
    ``n_levels`` fractions of the largest speed, inside the box ``|u_j| <= L_j`` and, with a
    ``speed_bound``, the ball ``|u|_2 <= L``. With ``curvature`` C (the forward-only car,
    ``C |u2| <= u1``): ``n_levels`` forward speeds times ``2 n_levels + 1`` yaw rates in
    ``[-L2, L2]``, those meeting the cone. ``u = 0`` is never a candidate (it never reaches).
    """
    bound = np.asarray(control_bound, dtype=float)
    if bound.shape != (2,) or not np.all(bound > 0) or not np.all(np.isfinite(bound)):
        raise InputError(f"control bound {bound.tolist()}; expected two positive finite numbers")
    levels = np.arange(1, n_levels + 1) / n_levels
    if curvature is None:
        angle = 2 * np.pi * np.arange(n_directions) / n_directions
        unit = np.column_stack([np.cos(angle), np.sin(angle)])
        # the largest step along each direction inside the box (and the ball)
        with np.errstate(divide="ignore"):
            reach = np.min(np.where(np.abs(unit) > 0, bound / np.abs(unit), np.inf), axis=1)
        if speed_bound is not None:
            reach = np.minimum(reach, float(speed_bound))
        return (levels[:, None, None] * reach[None, :, None] * unit[None]).reshape(-1, 2)
    speed = levels * bound[0]
    turn = np.linspace(-bound[1], bound[1], 2 * n_levels + 1)
    u1, u2 = np.meshgrid(speed, turn, indexing="ij")
    keep = float(curvature) * np.abs(u2) <= u1 * (1 + 1e-12)
    return np.column_stack([u1[keep], u2[keep]])


class ValueFeedback:
    """``u(x) = argmin_u  tau sum_j q_j(x) u_j^2 + V(x(tau; u))`` over candidates (longer
    holds where that does not descend: ``horizon``).

    A one-step look-ahead on the value function ``V`` of the solved program (the expected
    cost to go of :func:`pfnav.program.mdp.solve_policy_iteration`, interpolated multilinearly
    between the centres, :class:`GridValues`): the discrete Hamilton-Jacobi-Bellman
    minimisation the solver's policy meets at the centres, at any state. Unlike the ratio
    law it is defined wherever the vehicle can be pushed (off the density's support too),
    and where two routes tie (a map symmetric about the start-goal line) the first
    candidate of the lowest cost wins, so the loop leaves the ridge instead of stalling on
    the cancelling fluxes of two routes. The running cost that does not depend on ``u``
    (time, ``lambda b``) is the same for every candidate and left out.

    ``V`` is 0 on the sink; where it is undefined (NaN: obstacles and their margin, centres
    from which the sink cannot be reached) and beyond the domain's faces it is
    ``wall_factor`` x the largest finite value, so the look-ahead steers away from them.

    Parameters
    ----------
    basis : GaussianRBFGrid
    value : ndarray, shape (P,)
    dynamics : pfnav.world.dynamics.ControlAffine
    candidates : ndarray, shape (C, m)      (:func:`candidate_controls`)
    quadratic : ndarray, shape (m, P) or None
        ``q_j`` at the centres (the program's ``c_k R_j``); None: no control cost.
    lookahead : float or None
        ``tau``; None: the time the fastest candidate takes for the smallest position spacing.
    wall_factor : float
    horizon : int
        Where a one-step look-ahead reaches a wall's cells (there the interpolated ``V``
        dips where walls close in on a passage, and a one-step law chatters), each candidate
        is held for ``k tau``, ``k = 1..horizon``, and scored by its best ``k`` while the
        way stays out of the walls, so a dip narrower than the horizon does not hold the
        vehicle. The same where no candidate descends (every one-step total is at least
        ``V(x)``: a spurious minimum of the interpolant between centres); elsewhere the
        one-step choice stands.
    """

    form = "value"

    def __init__(
        self,
        basis: GaussianRBFGrid,
        value,
        dynamics,
        candidates,
        quadratic=None,
        lookahead: float | None = None,
        wall_factor: float = 2.0,
        horizon: int = 3,
    ):
        value = np.asarray(value, dtype=float)
        if value.shape != (basis.size,) or np.isinf(value).any():
            raise InputError(
                f"value function of shape {value.shape}; expected ({basis.size},) with "
                "finite entries or NaN"
            )
        finite = np.isfinite(value)
        if not finite.any():
            raise InputError("value function is NaN at every centre; expected a solved program")
        top = float(np.max(np.abs(value[finite])))
        wall = wall_factor * top if top > 0 else 1.0
        self.values = GridValues(basis, np.where(finite, value, wall), wall)
        #: the share of wall among a point's corners (> 1/2: in the wall)
        self.walls = GridValues(basis, (~finite).astype(float), 1.0)
        if int(horizon) != horizon or horizon < 1:
            raise InputError(f"look-ahead horizon {horizon!r}; expected an integer >= 1")
        self.horizon = int(horizon)
        self.candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
        if self.candidates.shape[1] != dynamics.control_dim or len(self.candidates) == 0:
            raise InputError(
                f"candidate controls of shape {self.candidates.shape}; expected (C, "
                f"{dynamics.control_dim}) with C >= 1"
            )
        self.quadratic = None
        if quadratic is not None:
            q = np.nan_to_num(np.atleast_2d(np.asarray(quadratic, dtype=float)))
            self.quadratic = [GridValues(basis, qj, 0.0) for qj in q]
        self.dynamics = dynamics
        if lookahead is None:
            planar = [i for i in range(basis.dim) if i not in basis.periodic]
            fastest = float(np.max(np.abs(self.candidates)))
            lookahead = float(np.min(basis.spacing[planar])) / fastest
        if not lookahead > 0:
            raise InputError(f"look-ahead {lookahead!r}; expected a positive time")
        self.lookahead = float(lookahead)
        self.basis = basis

    @property
    def control_dim(self) -> int:
        return self.candidates.shape[1]

    def __call__(self, x) -> np.ndarray:
        """Controls, shape ``(N, m)``, at states ``x`` of shape ``(N, n)``."""
        x = as_points(x, self.basis.dim, "points")
        n, c = x.shape[0], self.candidates.shape[0]
        xs = np.repeat(x, c, axis=0)
        us = np.tile(self.candidates, (n, 1))
        effort = np.zeros((n, c))
        if self.quadratic is not None:
            for j, qj in enumerate(self.quadratic):
                effort += qj(x)[:, None] * self.candidates[None, :, j] ** 2
        ahead = self.dynamics.step(xs, us, self.lookahead)
        best = self.values(ahead).reshape(n, c) + self.lookahead * effort
        choice = np.argmin(best, axis=1)
        # next to a wall the interpolated V dips where walls close in on a passage (a
        # one-step law chatters there), and where no candidate descends the one-step law
        # holds the vehicle at a spurious minimum of the interpolant (a car's V between
        # centres along a diagonal move rises before it falls: measured on the pipeline
        # suite's reversing car, 27 of 1000 dev starts stalled, turning in place): hold the
        # candidates longer while the way is clear
        wall_share = self.walls(ahead)
        near_wall = (wall_share.reshape(n, c) > 0).any(axis=1)
        hold = near_wall | (best.min(axis=1) >= self.values(x))
        if self.horizon > 1 and hold.any():
            rows = np.repeat(hold, c)
            best_w, xs_w, us_w = best[hold], xs[rows], us[rows]
            clear = wall_share[rows] < 0.5
            for k in range(2, self.horizon + 1):
                far = self.dynamics.step(xs_w, us_w, k * self.lookahead)
                value = self.values(far).reshape(-1, c) + k * self.lookahead * effort[hold]
                best_w = np.where(clear.reshape(-1, c), np.minimum(best_w, value), best_w)
                clear &= self.walls(far) < 0.5
            choice[hold] = np.argmin(best_w, axis=1)
        return self.candidates[choice]


def policy_feedback(basis: GaussianRBFGrid, policy_control) -> DensityFeedback:
    """The policy of policy iteration as a feedback law, defined wherever a vehicle can be
    pushed: ``u(x) = sum_k psi_k(x) u_k / sum_k psi_k(x)`` over the centres ``k`` where the
    policy is defined, ``u_k`` its net control there (``sum_b dir_b a_bk`` over control
    ``j``'s blocks).

    It is the ratio law with the weights ``psi_k(x) v_k`` replaced by ``psi_k(x)``: where
    the solution is one policy's occupation the ratio law is the same convex combination of
    the same ``u_k = w_k / v_k`` weighted by the density, so both agree on the support's
    centres, but this one needs no density: a vehicle that noise pushes off the support
    still gets the policy's control of the centres around it. ``|u_j| <= L_j`` (and the
    curvature cone) hold wherever it is defined, as for the ratio law; beyond every defined
    centre's cutoff (deep in an obstacle, the sink) it returns ``u = 0`` and counts it.

    Parameters
    ----------
    basis : GaussianRBFGrid
    policy_control : ndarray, shape (m, P)
        ``u_k`` per centre, NaN where the policy is undefined
        (:meth:`FeedbackData.of`: obstacles, the sink, centres that cannot reach it).
    """
    u = np.atleast_2d(np.asarray(policy_control, dtype=float))
    if u.shape[1] != basis.size:
        raise InputError(f"policy controls of shape {u.shape}; expected (m, {basis.size})")
    defined = np.all(np.isfinite(u), axis=0)
    if not defined.any():
        raise InputError("the policy is undefined at every centre; expected a solved program")
    return DensityFeedback(basis, defined.astype(float), np.where(defined[None, :], u, 0.0))


def policy_controls(solution, problem) -> np.ndarray | None:
    """The net control ``u_k`` of a policy-iteration solution's policy at every centre,
    ``(m, P)``, NaN where it is undefined (off the active centres, and where the value is
    NaN: no move reaches the sink); None for a solution without a policy."""
    policy = getattr(solution, "policy", None)
    if policy is None or problem is None:
        return None
    u = np.zeros((problem.n_controls, problem.n_basis))
    for bl, rates in zip(problem.blocks, policy, strict=True):
        u[bl.control] += bl.direction * rates
    defined = np.zeros(problem.n_basis, dtype=bool)
    defined[problem.active] = True
    if solution.value is not None:
        defined &= np.isfinite(solution.value)
    u[:, ~defined] = np.nan
    return u


@dataclass(frozen=True)
class FeedbackData:
    """What a feedback law is read off: a solution's ``v`` ``(P,)`` and ``w`` ``(m, P)`` and,
    from policy iteration, its value function ``value`` ``(P,)``, the program's control
    cost weights ``control_cost`` ``(m, P)`` (:meth:`NavigationProblem.control_cost`) and
    the policy's net control per centre ``policy`` ``(m, P)`` (:func:`policy_controls`)."""

    v: np.ndarray
    w: np.ndarray
    value: np.ndarray | None = None
    control_cost: np.ndarray | None = None
    policy: np.ndarray | None = None

    @classmethod
    def of(cls, solution, problem=None) -> FeedbackData:
        """From a :class:`pfnav.program.problem.NavigationSolution` and its problem."""
        value = getattr(solution, "value", None)
        cost = None if value is None or problem is None else problem.control_cost()
        return cls(solution.v, solution.w, value, cost, policy_controls(solution, problem))

    @classmethod
    def from_arrays(cls, arrays, prefix: str = "") -> FeedbackData:
        """From saved arrays ``v, w`` and, where saved, ``value, control_cost`` (names with
        ``prefix``)."""
        get = (
            arrays.get if hasattr(arrays, "get") else (lambda k: arrays[k] if k in arrays else None)
        )
        return cls(
            get(f"v{prefix}"),
            get(f"w{prefix}"),
            get(f"value{prefix}"),
            get(f"control_cost{prefix}"),
            get(f"policy{prefix}"),
        )

    def arrays(self, prefix: str = "") -> dict:
        """The arrays to save (:meth:`from_arrays` reads them back)."""
        out = {f"v{prefix}": self.v, f"w{prefix}": self.w}
        if self.value is not None:
            out[f"value{prefix}"] = self.value
            out[f"control_cost{prefix}"] = self.control_cost
        if self.policy is not None:
            out[f"policy{prefix}"] = self.policy
        return out


def feedback_for(
    form: str, data: FeedbackData, basis: GaussianRBFGrid, dynamics=None, candidates=None
):
    """The feedback law ``form`` (one of :data:`FEEDBACKS` or ``"auto"``) of solved ``data``.

    ``"auto"`` is ``"value"`` where ``data.value`` exists (policy iteration) and ``"ratio"``
    otherwise. ``"value"`` needs ``dynamics`` and ``candidates`` (:func:`candidate_controls`).
    """
    if form == "auto":
        form = "value" if data.value is not None else "ratio"
    if form not in FEEDBACKS:
        raise InputError(f"feedback {form!r}; expected 'auto' or one of {FEEDBACKS}")
    if form == "policy":
        if data.policy is None:
            raise InputError(
                "policy feedback of a solution without a policy; expected a solve by policy "
                "iteration (solver_options via: policy_iteration) or the ratio feedback"
            )
        return policy_feedback(basis, data.policy)
    if form != "value":
        return DensityFeedback(basis, data.v, data.w, form)
    if data.value is None:
        raise InputError(
            "value feedback of a solution without a value function; expected a solve by "
            "policy iteration (solver_options via: policy_iteration) or the ratio feedback"
        )
    if dynamics is None or candidates is None:
        raise InputError("value feedback needs the dynamics and the candidate controls")
    return ValueFeedback(basis, data.value, dynamics, candidates, data.control_cost)
