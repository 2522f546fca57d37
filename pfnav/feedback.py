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
Measured per call (CPU): 0.69 against 1.10 ms for 20 points of the Dubins basis (5^3
stencil), 2.6 against 2.4 ms for 200 points. tests/test_closed_loop.py checks that they
agree.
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
    shape ``(N, S)``: the flat indices of the ``S`` centres in the box stencil around each
    point (clipped into the grid where it sticks out; periodic coordinates wrap) and
    ``psi_k(x)``, 0 for a centre outside the grid or beyond the cutoff, so that
    ``(weight * v[index]).sum(1)`` is ``Psi(x) v`` exactly as :meth:`evaluate` sums it.
    """

    def __init__(self, basis: GaussianRBFGrid):
        self.basis = basis
        half = np.ceil(basis.cutoff * basis.sigma / basis.spacing).astype(int)
        self.offsets = [np.arange(-h, h + 1) for h in half]

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        basis = self.basis
        n_points, dim = x.shape[0], basis.dim
        flat = np.zeros((n_points,) + (1,) * dim, dtype=np.int64)
        r2 = np.zeros((n_points,) + (1,) * dim)
        valid = np.ones((n_points,) + (1,) * dim, dtype=bool)
        for i, n in enumerate(basis.shape):
            first = basis.axes[i][0]
            t = (x[:, i] - first) / basis.spacing[i]
            idx = np.rint(t).astype(np.int64)[:, None] + self.offsets[i][None, :]
            z2 = ((x[:, i][:, None] - (first + idx * basis.spacing[i])) / basis.sigma[i]) ** 2
            if i in basis.periodic:
                idx = np.mod(idx, n)
                ok = np.ones_like(idx, dtype=bool)
            else:
                ok = (idx >= 0) & (idx < n)
                idx = np.clip(idx, 0, n - 1)
            shape = [n_points] + [1] * dim
            shape[i + 1] = -1
            flat = flat * n + idx.reshape(shape)
            r2 = r2 + z2.reshape(shape)
            valid = valid & ok.reshape(shape)
        r2 = np.where(valid & (r2 <= basis.cutoff**2), r2, np.inf).reshape(n_points, -1)
        return flat.reshape(n_points, -1), np.exp(-0.5 * r2)  # exp(-inf) = 0: outside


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
        # columns w_1..w_m, v (and the gains): contiguous for the stencil form's gathers
        self._table = np.ascontiguousarray(np.concatenate([self.w.T, self.v[:, None]], axis=1))

    @property
    def control_dim(self) -> int:
        return self.w.shape[0]

    def __call__(self, x) -> np.ndarray:
        """Controls, shape ``(N, m)``, at states ``x`` of shape ``(N, n)``."""
        if self._stencil is not None:
            x = as_points(x, self.basis.dim, "points")
            index, weight = self._stencil(x)
            # one column at a time: 1-d gathers are cheaper than one (N, S, m + 1) gather
            table = self._gain.T if self.form == "coefficient" else self._table
            sums = np.stack([(weight * col[index]).sum(axis=1) for col in table.T], axis=1)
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
        self.n_undefined += int(np.count_nonzero(~defined))
        u = np.zeros_like(num)
        u[defined] = num[defined] / den[defined, None]
        return u

    def density(self, x) -> np.ndarray:
        """``rho(x) = Psi(x)^T v``, shape ``(N,)``."""
        return np.asarray(self.basis.evaluate(x) @ self.v)
