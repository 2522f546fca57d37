"""Feedback laws read off a solved density (FORMULATION.md section 5).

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
tests/test_closed_loop.py checks the stencil against the sparse evaluation and a
brute-force sum over every centre.
"""

from __future__ import annotations

import numpy as np

from pfnav.basis import GaussianRBFGrid
from pfnav.errors import InputError
from pfnav.sets import as_points

FORMS = ("ratio", "coefficient")
EVALUATIONS = ("stencil", "sparse")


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
