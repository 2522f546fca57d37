"""Data-driven transfer operators (paper Sec. IV-A): EDMD, A-NSDMD, generators.

Conventions (FORMULATION.md section 3). With ``Psi_X = Psi(X)`` of shape ``(Q, P)`` (samples
as rows) the paper's Gram matrices are ``G = Psi_X^T Psi_X / Q`` and ``A = Psi_X^T Psi_Y / Q``
and the Koopman matrix is ``U = G^{-1} A`` (``P x P``). A-NSDMD row-normalises ``U``; the
Perron-Frobenius matrix acting on density *coefficients* is ``P = U^T``, whose columns then
sum to one, so ``sum(v)`` is conserved. Generators: ``M0 = (P^0 - I)/dt`` and
``Mj = (P^j - I)/dt - M0``.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.io import load_diagnostics, load_sparse, save_model_npz
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.flow_terms import SIGNED, Backend, FlowTerms, FluxBlock
from pfnav.learning.nsdmd import nsdmd
from pfnav.learning.velocities import centre_velocities
from pfnav.world.dynamics import SnapshotData

METHODS = ("edmd", "ansdmd", "nsdmd")
#: "moment": P = U^T, as the paper (propagates int psi rho); "coefficient": G^-1 U^T G
FORMS = ("moment", "coefficient")
#: methods whose P-F matrices conserve mass (A-NSDMD by normalisation, NSDMD exactly)
CONSERVING = ("ansdmd", "nsdmd")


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
    """The fitted Galerkin model: P-F matrices and sparse generators on ``P`` RBFs.

    Attributes
    ----------
    pf : ndarray, shape (m + 1, P, P)
        ``pf[0] = P^0`` (u = 0) and ``pf[j] = P^j`` (u = e_j), acting on ``v``.
    generators : tuple of csr_matrix, each (P, P)
        ``(M0, M1, ..., Mm)``, entries below ``drop_tolerance`` times the largest entry
        of all generators dropped.
    dt : float
    method : str
    diagnostics : dict
        ``min_entry`` (smallest entry over all ``pf``), ``markov_residual``
        (``max |mu^T P - mu^T|`` for the conserved weights ``mu``), ``kept_fraction`` of
        generator entries, ``min_offdiagonal`` (smallest off-diagonal generator entry;
        negative: not a Markov generator).
    velocities : ndarray, shape (m + 1, P, n)
        Learned velocities at the centres (:func:`pfnav.learning.velocities.centre_velocities`).
    form : {"moment", "coefficient"}
    conserved : ndarray, shape (P,)
        Weights ``mu`` with ``mu^T P^j = mu^T`` for A-NSDMD / NSDMD (ones in the moment
        form, ``G 1`` in the coefficient form).
    """

    pf: np.ndarray
    generators: tuple
    dt: float
    method: str
    diagnostics: dict = field(default_factory=dict)
    velocities: np.ndarray | None = None
    form: str = "moment"
    conserved: np.ndarray | None = None
    discretisation: str = "coefficients"

    @property
    def n_basis(self) -> int:
        return self.pf.shape[1]

    @property
    def n_controls(self) -> int:
        return self.pf.shape[0] - 1

    def mass_weights(self) -> np.ndarray:
        return np.ones(self.n_basis) if self.conserved is None else self.conserved

    def flow_terms(self, forward_only: tuple[int, ...] = ()) -> FlowTerms:
        """One signed flux per control; the Galerkin generator loses no mass through the
        faces (its rows of blocked centres stay in the Liouville equation)."""
        if self.velocities is None:
            raise InputError(
                "these operators hold no learned velocities (saved by an older pfnav); "
                "expected operators refitted by the operators stage"
            )
        zero = np.zeros(self.n_basis)
        blocks = tuple(
            FluxBlock(j, SIGNED, self.generators[j + 1], zero) for j in range(self.n_controls)
        )
        return FlowTerms(self.generators[0], zero, blocks, self.velocities, counts_losses=False)

    def save(self, path) -> None:
        arrays = {"pf": self.pf, "dt": self.dt, "method": self.method, "form": self.form}
        if self.velocities is not None:
            arrays["velocities"] = self.velocities
        if self.conserved is not None:
            arrays["conserved"] = self.conserved
        save_model_npz(
            path,
            arrays,
            {f"M{k}": mat for k, mat in enumerate(self.generators)},
            self.diagnostics,
        )

    @classmethod
    def load(cls, path) -> TransferOperators:
        with np.load(path) as f:
            pf = f["pf"]
            p = pf.shape[1]
            gens = tuple(load_sparse(f, f"M{k}", (p, p)) for k in range(pf.shape[0]))
            return cls(
                pf,
                gens,
                float(f["dt"]),
                str(f["method"]),
                load_diagnostics(f),
                f["velocities"] if "velocities" in f.files else None,
                str(f["form"]) if "form" in f.files else "moment",
                f["conserved"] if "conserved" in f.files else None,
            )


def _keep(u, g, a, index):
    return u, None


def _row_normalised(u, g, a, index):
    return row_normalise(u), None


def _nsdmd(u, g, a, index):
    fitted = nsdmd(g, a, k0=row_normalise(u))
    if not fitted.success:
        warnings.warn(
            f"NSDMD for input {index} stopped at status {fitted.status!r} with optimality gap "
            f"{fitted.gap:.3g}; the operator is feasible but not certified optimal",
            RuntimeWarning,
            stacklevel=3,
        )
    return fitted.K, fitted


#: method -> how the Koopman matrix gets its structure: (U, G, A, flow index) -> (K, result)
STRUCTURE = {"edmd": _keep, "ansdmd": _row_normalised, "nsdmd": _nsdmd}


class TransferOperatorEstimator:
    """Learn P-F operators and generators from snapshot data (estimator; model: TransferOperators).

    Parameters
    ----------
    basis : GaussianRBFGrid
    method : {"ansdmd", "edmd", "nsdmd"}
        ``"ansdmd"`` row-normalises the EDMD Koopman matrix (the paper's A-NSDMD);
        ``"nsdmd"`` solves the exact NSDMD problem (:func:`pfnav.learning.nsdmd.nsdmd`, started from
        A-NSDMD's matrix; the fitted ``nsdmd_results_`` hold one result per matrix);
        ``"edmd"`` keeps it as it is.
    regularization : float
        Tikhonov weight relative to ``trace(G)/P`` (0: none).
    drop_tolerance : float
        Relative threshold below which generator entries are dropped.
    form : {"moment", "coefficient"}
        ``"moment"``: ``P = K^T`` (the paper's; it propagates the moments ``int psi rho``).
        ``"coefficient"``: ``P = G^-1 K^T G``, which propagates the coefficients ``v`` of
        ``rho = Psi^T v`` (FORMULATION.md section 3); ``G`` includes the regularisation.
    bandwidth : float
        Window of the learned centre velocities in units of sigma
        (:func:`pfnav.learning.velocities.centre_velocities`; the program's no-approach rows).
    """

    def __init__(
        self,
        basis: GaussianRBFGrid,
        method: str = "ansdmd",
        regularization: float = 0.0,
        drop_tolerance: float = 1e-3,
        form: str = "moment",
        bandwidth: float = 0.5,
    ):
        self.basis = basis
        self.method = method
        self.regularization = regularization
        self.drop_tolerance = drop_tolerance
        self.form = form
        self.bandwidth = bandwidth

    def fit(self, data: SnapshotData) -> TransferOperatorEstimator:
        if self.method not in METHODS:
            raise InputError(f"method={self.method!r}; expected one of {METHODS}")
        if self.form not in FORMS:
            raise InputError(f"form={self.form!r}; expected one of {FORMS}")
        if not 0 <= self.drop_tolerance < 1:
            raise InputError(f"drop_tolerance={self.drop_tolerance!r}; expected 0 <= tol < 1")
        t0 = time.perf_counter()
        psi_x = self.basis.evaluate(data.x)
        g = (psi_x.T @ psi_x).toarray() / data.n_samples
        timings = {"basis": time.perf_counter() - t0, "fit": 0.0}
        t = time.perf_counter()
        factor = factor_gram(g, self.regularization)  # G is shared by every flow
        timings["fit"] += time.perf_counter() - t
        g_reg = g + self.regularization * np.trace(g) / g.shape[0] * np.eye(g.shape[0])
        structure = STRUCTURE[self.method]
        pfs, results = [], []
        for index, y in enumerate(data.y):
            t = time.perf_counter()
            a = (psi_x.T @ self.basis.evaluate(y)).toarray() / data.n_samples
            timings["basis"] += time.perf_counter() - t
            t = time.perf_counter()
            k, result = structure(edmd(g, a, factor=factor), g, a, index)
            results.append(result)
            # coefficient form: v' = G^-1 K^T G v, the matrix that acts on rho's coefficients
            pf = k.T if self.form == "moment" else sla.cho_solve(factor, k.T @ g_reg)
            pfs.append(pf)
            timings["fit"] += time.perf_counter() - t
        conserved = None
        if self.form == "coefficient":
            mu = g_reg.sum(axis=1)
            conserved = mu / mu.mean()
        t = time.perf_counter()
        velocities = centre_velocities(self.basis, data, float(self.bandwidth))
        timings["velocities"] = time.perf_counter() - t
        model = build_model(np.stack(pfs), data.dt, self.method, self.drop_tolerance, conserved)
        self.model_ = dataclasses.replace(model, velocities=velocities, form=self.form)
        if self.method == "nsdmd":
            self.nsdmd_results_ = tuple(results)
        self.timings_ = {**timings, "total": time.perf_counter() - t0}
        return self

    def fetch_model(self) -> TransferOperators:
        return self.model_


def build_model(
    pf: np.ndarray, dt: float, method: str, drop_tolerance: float, conserved=None
) -> TransferOperators:
    """Generators and diagnostics from P-F matrices ``pf`` of shape ``(m + 1, P, P)``
    (``conserved``: the weights ``mu`` the matrices conserve; None: ones)."""
    p = pf.shape[1]
    eye = np.eye(p)
    m0 = (pf[0] - eye) / dt
    dense = [m0] + [(pf[j] - eye) / dt - m0 for j in range(1, pf.shape[0])]
    # one threshold for all generators: M0 of a driftless system is round-off only
    cut = drop_tolerance * max(np.abs(mat).max() for mat in dense)
    gens = tuple(sparsify(mat, cut) for mat in dense)
    mu = np.ones(p) if conserved is None else np.asarray(conserved, dtype=float)
    if method in CONSERVING:
        # dropping small entries breaks mu^T M = 0 (measured: by 0.4 % of the largest entry
        # at 8 x 8 RBFs); the diagonal takes up what the dropped entries carried
        gens = tuple(conserve_columns(g, mu) for g in gens)
    diagnostics = {
        "min_entry": float(pf.min()),
        "markov_residual": float(np.abs(np.einsum("k,jkl->jl", mu, pf) - mu).max()),
        "kept_fraction": float(np.mean([g.nnz / p**2 for g in gens])),
        "min_offdiagonal": float(min((g - sp.diags(g.diagonal())).min() for g in gens)),
    }
    return TransferOperators(pf, gens, float(dt), method, diagnostics, conserved=conserved)


def conserve_columns(gen: sp.csr_matrix, mu: np.ndarray) -> sp.csr_matrix:
    """``gen`` with its diagonal set so that ``mu^T gen = 0`` (the mass ``mu^T v`` kept)."""
    off = gen - sp.diags(gen.diagonal())
    diag = -(mu @ off) / mu
    return (off + sp.diags(diag)).tocsr()


def _galerkin_backend(method: str) -> Backend:
    def make(basis, options):
        return TransferOperatorEstimator(
            basis,
            method=method,
            regularization=float(options.get("regularization", 0.0)),
            drop_tolerance=float(options.get("drop_tolerance", 1e-3)),
            form=options.get("form", "moment"),
            bandwidth=float(options.get("bandwidth", 0.5)),
        )

    keys = ("regularization", "drop_tolerance", "form", "bandwidth")
    return Backend(method, make, TransferOperators.load, keys)


GALERKIN_BACKENDS = tuple(_galerkin_backend(m) for m in METHODS)
