"""Feedback laws read off a solved density (FORMULATION.md section 5).

``ratio`` (the paper's): ``u(x) = Psi(x)^T w / Psi(x)^T v``. Since it is a convex
combination of the ratios ``w_k / v_k`` with weights ``psi_k(x) v_k``, ``|u_j| <= L_j``
holds wherever ``Psi(x)^T v > 0``. Where ``Psi(x)^T v`` is 0 (beyond every function's
cut-off, or only on blocked functions) the law is undefined; it returns ``u = 0`` there and
counts the evaluations in ``n_undefined``.

``coefficient`` (the authors' code): ``u(x) = sum_k (w_k / v_k) psi_k(x)``, with
``w_k / v_k = 0`` where ``v_k = 0``. It carries no bound guarantee (sum_k psi_k can
exceed 1).
"""

from __future__ import annotations

import numpy as np

from pfnav.basis import GaussianRBFGrid
from pfnav.errors import InputError

FORMS = ("ratio", "coefficient")


class DensityFeedback:
    """``u = k(x)`` from density and flux coefficients.

    Parameters
    ----------
    basis : GaussianRBFGrid
    v : ndarray, shape (P,)
    w : ndarray, shape (m, P)
    form : {"ratio", "coefficient"}
    """

    def __init__(self, basis: GaussianRBFGrid, v, w, form: str = "ratio"):
        if form not in FORMS:
            raise InputError(f"feedback form {form!r}; expected one of {FORMS}")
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
        self.n_undefined = 0
        if form == "coefficient":
            with np.errstate(divide="ignore", invalid="ignore"):
                self._gain = np.where(v > 1e-12 * v.max(), w / v, 0.0)

    @property
    def control_dim(self) -> int:
        return self.w.shape[0]

    def __call__(self, x) -> np.ndarray:
        """Controls, shape ``(N, m)``, at states ``x`` of shape ``(N, n)``."""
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
