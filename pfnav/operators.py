"""Data-driven transfer operators (paper Sec. IV-A): EDMD, A-NSDMD, generators.

Conventions (FORMULATION.md section 3). With ``Psi_X = Psi(X)`` of shape ``(Q, P)`` (samples
as rows) the paper's Gram matrices are ``G = Psi_X^T Psi_X / Q`` and ``A = Psi_X^T Psi_Y / Q``
and the Koopman matrix is ``U = G^{-1} A`` (``P x P``). A-NSDMD row-normalises ``U``; the
Perron-Frobenius matrix acting on density *coefficients* is ``P = U^T``, whose columns then
sum to one, so ``sum(v)`` is conserved. Generators: ``M0 = (P^0 - I)/dt`` and
``Mj = (P^j - I)/dt - M0``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import SnapshotData
from pfnav.errors import InputError
from pfnav.io import load_diagnostics, load_sparse, save_model_npz
from pfnav.nsdmd import nsdmd

METHODS = ("edmd", "ansdmd", "nsdmd")


def gram_matrices(psi_x: sp.spmatrix, psi_y: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """``G = Psi_X^T Psi_X / Q`` and ``A = Psi_X^T Psi_Y / Q`` as dense ``(P, P)`` arrays."""
    q = psi_x.shape[0]
    g = (psi_x.T @ psi_x).toarray() / q
    a = (psi_x.T @ psi_y).toarray() / q
    return g, a


def factor_gram(g: np.ndarray, regularization: float = 0.0):
    """Cholesky factor of ``G + lam I``, ``lam = regularization * trace(G) / P``.

    A Gram matrix that is not positive definite (too few samples for the basis) raises
    rather than being silently pseudo-inverted.
    """
    p = g.shape[0]
    lam = regularization * np.trace(g) / p
    try:
        return sla.cho_factor(g + lam * np.eye(p), lower=False, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise InputError(
            f"Gram matrix G ({p} x {p}) is not positive definite with regularization="
            f"{regularization:g}; expected more samples per basis function or regularization > 0"
        ) from exc


def edmd(g: np.ndarray, a: np.ndarray, regularization: float = 0.0, factor=None) -> np.ndarray:
    """Koopman matrix ``U = (G + lam I)^{-1} A`` by a Cholesky solve, shape ``(P, P)``.

    ``factor`` (from :func:`factor_gram`) is reused when given: every flow of one data set
    shares ``G``, so it is factorised once.
    """
    if factor is None:
        factor = factor_gram(g, regularization)
    return sla.cho_solve(factor, a, check_finite=False)


def row_normalise(u: np.ndarray) -> np.ndarray:
    """A-NSDMD: ``U_ij / sum_j U_ij`` (paper eq. (pos)); rows then sum to one."""
    s = u.sum(axis=1, keepdims=True)
    if np.any(np.abs(s) < 1e-12):
        bad = int(np.argmin(np.abs(s)))
        raise InputError(
            f"row {bad} of the Koopman matrix sums to {s[bad, 0]:.3g}; expected a row sum "
            "away from 0 for A-NSDMD (basis function without data?)"
        )
    return u / s


def sparsify(m: np.ndarray, cut: float) -> sp.csr_matrix:
    """Drop entries of magnitude below ``cut`` (RBFs are local; FORMULATION.md section 3)."""
    return sp.csr_matrix(np.where(np.abs(m) >= cut, m, 0.0))


@dataclass(frozen=True)
class TransferOperators:
    """The fitted model: P-F matrices and sparse generators on a basis of ``P`` functions.

    Attributes
    ----------
    pf : ndarray, shape (m + 1, P, P)
        ``pf[0] = P^0`` (u = 0) and ``pf[j] = P^j`` (u = e_j), acting on coefficients.
    generators : tuple of csr_matrix, each (P, P)
        ``(M0, M1, ..., Mm)``, entries below ``drop_tolerance`` times the largest entry
        of all generators dropped.
    dt : float
    method : str
    diagnostics : dict
        ``min_entry`` (smallest entry over all ``pf``), ``markov_residual``
        (``max |1^T P - 1|``), ``kept_fraction`` of generator entries.
    """

    pf: np.ndarray
    generators: tuple
    dt: float
    method: str
    diagnostics: dict = field(default_factory=dict)

    @property
    def n_basis(self) -> int:
        return self.pf.shape[1]

    def save(self, path) -> None:
        save_model_npz(
            path,
            {"pf": self.pf, "dt": self.dt, "method": self.method},
            {f"M{k}": mat for k, mat in enumerate(self.generators)},
            self.diagnostics,
        )

    @classmethod
    def load(cls, path) -> TransferOperators:
        with np.load(path) as f:
            pf = f["pf"]
            p = pf.shape[1]
            gens = tuple(load_sparse(f, f"M{k}", (p, p)) for k in range(pf.shape[0]))
            return cls(pf, gens, float(f["dt"]), str(f["method"]), load_diagnostics(f))


class TransferOperatorEstimator:
    """Learn P-F operators and generators from snapshot data (estimator; model: TransferOperators).

    Parameters
    ----------
    basis : GaussianRBFGrid
    method : {"ansdmd", "edmd", "nsdmd"}
        ``"ansdmd"`` row-normalises the EDMD Koopman matrix (the paper's A-NSDMD);
        ``"nsdmd"`` solves the exact NSDMD problem (:func:`pfnav.nsdmd.nsdmd`, started from
        A-NSDMD's matrix; the fitted ``nsdmd_results_`` hold one result per matrix);
        ``"edmd"`` keeps it as it is.
    regularization : float
        Tikhonov weight relative to ``trace(G)/P`` (0: none).
    drop_tolerance : float
        Relative threshold below which generator entries are dropped.
    """

    def __init__(
        self,
        basis: GaussianRBFGrid,
        method: str = "ansdmd",
        regularization: float = 0.0,
        drop_tolerance: float = 1e-3,
    ):
        self.basis = basis
        self.method = method
        self.regularization = regularization
        self.drop_tolerance = drop_tolerance

    def fit(self, data: SnapshotData) -> TransferOperatorEstimator:
        if self.method not in METHODS:
            raise InputError(f"method={self.method!r}; expected one of {METHODS}")
        if not 0 <= self.drop_tolerance < 1:
            raise InputError(f"drop_tolerance={self.drop_tolerance!r}; expected 0 <= tol < 1")
        t0 = time.perf_counter()
        psi_x = self.basis.evaluate(data.x)
        g = (psi_x.T @ psi_x).toarray() / data.n_samples
        timings = {"basis": time.perf_counter() - t0, "fit": 0.0}
        t = time.perf_counter()
        factor = factor_gram(g, self.regularization)  # G is shared by every flow
        timings["fit"] += time.perf_counter() - t
        pfs, nsdmd_results = [], []
        for y in data.y:
            t = time.perf_counter()
            a = (psi_x.T @ self.basis.evaluate(y)).toarray() / data.n_samples
            timings["basis"] += time.perf_counter() - t
            t = time.perf_counter()
            u = edmd(g, a, factor=factor)
            if self.method == "ansdmd":
                u = row_normalise(u)
            elif self.method == "nsdmd":
                fitted = nsdmd(g, a, k0=row_normalise(u))
                if not fitted.success:
                    warnings.warn(
                        f"NSDMD for input {len(pfs)} stopped at status {fitted.status!r} with "
                        f"optimality gap {fitted.gap:.3g}; the operator is feasible but not "
                        "certified optimal",
                        RuntimeWarning,
                        stacklevel=2,
                    )
                nsdmd_results.append(fitted)
                u = fitted.K
            pfs.append(u.T)
            timings["fit"] += time.perf_counter() - t
        self.model_ = build_model(np.stack(pfs), data.dt, self.method, self.drop_tolerance)
        if self.method == "nsdmd":
            self.nsdmd_results_ = tuple(nsdmd_results)
        self.timings_ = {**timings, "total": time.perf_counter() - t0}
        return self

    def fetch_model(self) -> TransferOperators:
        return self.model_


def build_model(pf: np.ndarray, dt: float, method: str, drop_tolerance: float) -> TransferOperators:
    """Generators and diagnostics from P-F matrices ``pf`` of shape ``(m + 1, P, P)``."""
    p = pf.shape[1]
    eye = np.eye(p)
    m0 = (pf[0] - eye) / dt
    dense = [m0] + [(pf[j] - eye) / dt - m0 for j in range(1, pf.shape[0])]
    # one threshold for all generators: M0 of a driftless system is round-off only
    cut = drop_tolerance * max(np.abs(mat).max() for mat in dense)
    gens = tuple(sparsify(mat, cut) for mat in dense)
    diagnostics = {
        "min_entry": float(pf.min()),
        "markov_residual": float(np.abs(pf.sum(axis=1) - 1.0).max()),
        "kept_fraction": float(np.mean([g.nnz / p**2 for g in gens])),
    }
    return TransferOperators(pf, gens, float(dt), method, diagnostics)
