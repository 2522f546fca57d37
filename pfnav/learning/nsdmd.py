"""Exact NSDMD: the least-squares Koopman fit with positivity and the Markov property imposed.

FORMULATION.md section 3 (paper Sec. IV-A, after Huang and Vaidya): with the Gram matrices
``G = Psi_X^T Psi_X / Q`` and ``A = Psi_X^T Psi_Y / Q`` (both ``(P, P)``),

    minimise  ||G K - A||_F   subject to  K >= 0 (entrywise),  K 1 = 1,

and the Perron-Frobenius matrix on density coefficients is ``P = K^T``. A-NSDMD
(:func:`pfnav.learning.operators.row_normalise` of ``U = G^{-1} A``) is the cheap approximation that
drops ``K >= 0`` and replaces the Markov constraint by normalisation.

Two solvers return the same :class:`NSDMDResult`:

- :func:`pfnav.learning.nsdmd_reference.nsdmd_reference`: the problem written directly in
  cvxpy (a QP in ``P^2`` unknowns, solved by Clarabel). Generic, and the oracle of the
  tests; only for a few dozen functions.
- :func:`nsdmd` (the default, fast): accelerated projected gradient on a working set of
  basis neighbours, with an exact per-row simplex projection
  (:func:`pfnav.learning.simplex.project_rows_to_simplex`) and a certificate of optimality
  over the *full* ``P x P`` problem. See its docstring for why this is the default.

The objective reported everywhere is ``||G K - A||_F`` (not squared); the optimality
certificate ``gap`` bounds the *squared* objective's excess over the optimum.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.learning.simplex import project_rows_to_simplex

__all__ = [
    "NSDMDResult",
    "check_gram_pair",
    "constraint_summary",
    "markov_projection",
    "nsdmd",
    "nsdmd_objective",
]


@dataclass(frozen=True)
class NSDMDResult:
    """Outcome of an NSDMD fit (scipy.optimize style).

    Attributes
    ----------
    K : ndarray, shape (P, P)
        Koopman matrix; rows lie on the probability simplex (``P = K.T``).
    objective : float
        ``||G K - A||_F`` at ``K``.
    status : str
        ``"optimal"`` (certified to tolerance) or ``"max_iter"`` for :func:`nsdmd`;
        the cvxpy status for :func:`nsdmd_reference`.
    success : bool
    n_iter : int
        Gradient iterations (all working-set rounds) or interior-point iterations.
    seconds : float
        Wall-clock time of the whole call (set-up, canonicalisation, solve).
    markov_residual : float
        ``max_i |sum_j K_ij - 1|``.
    min_entry : float
        ``min_ij K_ij``.
    solver : str
        ``"apg-local"``, ``"apg-dense"`` or ``"cvxpy-<SOLVER>"``.
    gap : float
        Certified bound on ``||G K - A||_F^2 - min ||G K' - A||_F^2`` over the full problem
        (Frank-Wolfe gap); ``nan`` for the reference.
    support : int
        Number of unknowns in the final working set (``P^2`` for the dense and the
        reference solvers).
    n_rounds : int
        Working-set rounds (1 when the first working set is already certified).
    """

    K: np.ndarray
    objective: float
    status: str
    success: bool
    n_iter: int
    seconds: float
    markov_residual: float
    min_entry: float
    solver: str
    gap: float = float("nan")
    support: int = 0
    n_rounds: int = 1

    @property
    def pf(self) -> np.ndarray:
        """Perron-Frobenius matrix ``K^T``, shape ``(P, P)``."""
        return self.K.T


# --- input checks and small helpers --------------------------------------------------------


def check_gram_pair(g, a) -> tuple[np.ndarray, np.ndarray]:
    """Return ``G`` and ``A`` as float arrays of shape ``(P, P)`` or raise :class:`InputError`."""
    g = _as_square(g, "G")
    a = _as_square(a, "A")
    if g.shape != a.shape:
        raise InputError(f"G has shape {g.shape} and A has shape {a.shape}; expected equal shapes")
    return g, a


def _as_square(m, name: str) -> np.ndarray:
    if sp.issparse(m):
        m = m.toarray()
    arr = np.asarray(m, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] < 1:
        raise InputError(f"{name} has shape {np.shape(m)}; expected a square (P, P) matrix")
    if not np.all(np.isfinite(arr)):
        i, j = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name}[{i}, {j}] = {arr[i, j]}; expected finite entries")
    return arr


def nsdmd_objective(g, a, k) -> float:
    """``||G K - A||_F`` for dense or sparse ``G``, ``A`` and ``K`` of shape ``(P, P)``."""
    r = g @ k - a
    if sp.issparse(r):
        return float(np.sqrt((r.multiply(r)).sum()))
    return float(np.linalg.norm(np.asarray(r)))


def constraint_summary(k: np.ndarray) -> tuple[float, float]:
    """``(max_i |sum_j K_ij - 1|, min_ij K_ij)`` of ``K`` ``(P, P)``: how far from the set."""
    return float(np.abs(k.sum(axis=1) - 1.0).max()), float(k.min())


def markov_projection(u) -> np.ndarray:
    """The matrix of the constraint set nearest to ``u`` (row-wise simplex projection)."""
    u = _as_square(u, "U")
    return project_rows_to_simplex(u)[0]


# --- the fast solver ------------------------------------------------------------------------


def nsdmd(
    g,
    a,
    k0=None,
    *,
    support: str = "auto",
    neighbour_tol: float = 1e-2,
    rtol: float = 1e-8,
    atol: float = 1e-15,
    max_iter: int = 20000,
    max_rounds: int = 8,
    check_every: int = 10,
    progress: bool = False,
) -> NSDMDResult:
    """Exact NSDMD by accelerated projected gradient on a working set, with a certificate.

    Algorithm. ``f(K) = ||G K - A||_F^2`` has gradient ``2 (H K - B)`` with ``H = G^T G``,
    ``B = G^T A``; the constraint set is a product of one probability simplex per *row*.
    FISTA with gradient restarts (O'Donoghue and Candes 2015) steps in the diagonal metric
    ``D = diag(2 |H| 1)`` (row sums of ``|H|``): ``D - 2H`` is diagonally dominant, hence
    ``D >= 2H``, so the step is safe without an eigenvalue computation, and because ``D``
    is constant along each row the metric projection is still the exact Euclidean simplex
    projection of each row (:func:`project_rows_to_simplex`). The Frank-Wolfe gap
    ``sum_i (<grad_i, k_i> - min_j grad_ij) >= f(K) - f*`` is a computable certificate; the
    solve stops when it is at most ``rtol f(K) + atol ||A||_F^2``.

    Working set. RBFs are local: ``G`` and ``A`` vanish between centres further apart than
    twice the cut-off, and the optimum is sparser still (about two entries per row for the
    Example-1 operators: a nonnegative, Markov row interpolates a small shift between
    neighbouring centres). With ``support="local"`` the unknowns are first restricted to
    the strongly overlapping pairs, ``|G_ij| >= neighbour_tol sqrt(G_ii G_jj)`` (for
    ``sigma = d/2`` the default 1e-2 keeps centres up to two spacings apart), plus the
    diagonal. The objective separates over columns of ``K``, so ``H`` is needed only on the
    blocks ``H[S_j, S_j]`` of the support ``S_j`` of column ``j``, and a gradient costs
    ``O(P s^2)`` for ``s`` unknowns per column instead of ``O(P^3)``. The restriction is
    *not* trusted: after each solve the gradient of the full ``P x P`` problem is formed
    (sparse products) and the full Frank-Wolfe gap is checked; entries that would lower the
    objective (gradient below the row's multiplier) join the working set and the solve
    resumes. So the returned ``K`` is certified optimal for the unrestricted problem to the
    stated tolerance. If the optimum wants entries where the gradient is exactly zero (mass
    spread thinly over far functions), or the working set stops being sparse, the solve
    finishes in dense mode and says so in ``solver``.

    Why the default. Against the cvxpy/Clarabel formulation (interior point on ``P^2``
    unknowns, factorising a ``P^2``-sized KKT system) and against ADMM with a cached
    eigendecomposition of ``G`` (two dense ``P^3`` products per iteration), this costs
    ``O(P s^2)`` per iteration and needs a few hundred iterations (the metric's condition
    number is that of ``G^2``, about 1e3 for ``sigma = d/2``), and it ends with a
    certificate rather than a solver's status. ``support="dense"`` runs the same iteration
    on full ``P x P`` matrices (BLAS products, sort-based projection): the cross-check.

    Parameters
    ----------
    g, a : array_like or sparse, shape (P, P)
        ``G`` and ``A`` as in :func:`pfnav.learning.operators.gram_matrices`.
    k0 : array_like, shape (P, P), optional
        Starting matrix, projected onto the constraint set (on the working set). Default:
        A-NSDMD's matrix, the row-normalised ``G^{-1} A``.
    support : {"auto", "local", "dense"}
        ``"auto"``: local unless the working set is not sparse (a column holding more than
        half of the rows, as for a dense ``G``) or its blocks exceed ``LOCAL_BLOCK_LIMIT``.
    neighbour_tol : float
        Normalised Gram entry above which a pair starts in the working set (0: the whole
        pattern of ``G``). Changes the speed, not the answer.
    rtol, atol : float
        Stopping tolerances of the certificate (relative to ``f(K)`` and to ``||A||_F^2``).
    max_iter : int
        Gradient iterations in total.
    max_rounds : int
        Working-set rounds.
    check_every : int
        Iterations between evaluations of the certificate.
    progress : bool
        Print one line per working-set round.

    Returns
    -------
    NSDMDResult
    """
    t0 = time.perf_counter()
    g, a = check_gram_pair(g, a)
    if support not in ("auto", "local", "dense"):
        raise InputError(f"support={support!r}; expected 'auto', 'local' or 'dense'")
    for name, val in (("rtol", rtol), ("atol", atol), ("neighbour_tol", neighbour_tol)):
        if not (np.isfinite(val) and val >= 0):
            raise InputError(f"{name}={val!r}; expected a finite number >= 0")
    for name, val in (
        ("max_iter", max_iter),
        ("max_rounds", max_rounds),
        ("check_every", check_every),
    ):
        if int(val) != val or val < 1:
            raise InputError(f"{name}={val!r}; expected a positive integer")
    if k0 is None:
        k0 = _ansdmd_start(g, a)
    else:
        k0 = _as_square(k0, "k0")
        if k0.shape != g.shape:
            raise InputError(f"k0 has shape {k0.shape}; expected {g.shape}")
    problem = _Problem(g, a)
    pattern = problem.initial_pattern(neighbour_tol)
    if support == "dense" or (support == "auto" and not _local_pays(pattern)):
        state = _solve_dense(problem, k0, rtol, atol, max_iter, check_every, n_iter=0)
        rounds, solver = 1, "apg-dense"
    else:
        state, rounds, solver = _solve_local(
            problem, pattern, k0, rtol, atol, max_iter, max_rounds, check_every, progress
        )
    k, n_iter, gap, ok, support_size = state
    markov, min_entry = constraint_summary(k)
    return NSDMDResult(
        K=k,
        objective=nsdmd_objective(problem.g_sp, problem.a_sp, k),
        status="optimal" if ok else "max_iter",
        success=bool(ok),
        n_iter=int(n_iter),
        seconds=time.perf_counter() - t0,
        markov_residual=markov,
        min_entry=min_entry,
        solver=solver,
        gap=float(gap),
        support=int(support_size),
        n_rounds=int(rounds),
    )


#: largest ``P^2`` for which ``H`` and ``B`` are gathered from dense copies (256 MB each)
DENSE_GATHER_LIMIT = 2**25

#: largest number of entries of the padded column blocks ``H[S_j, S_j]`` (512 MB)
LOCAL_BLOCK_LIMIT = 2**26


def _local_pays(pattern: sp.csr_matrix) -> bool:
    """Whether the working set is sparse enough for the local solver to beat dense BLAS:
    columns hold at most half of all rows and the blocks fit in ``LOCAL_BLOCK_LIMIT``."""
    p = pattern.shape[0]
    s = int(np.diff(pattern.tocsc().indptr).max())
    return 2 * s <= p and p * s * s <= LOCAL_BLOCK_LIMIT


def _ansdmd_start(g: np.ndarray, a: np.ndarray) -> np.ndarray:
    """A-NSDMD's matrix (row-normalised ``G^{-1} A``) as the default starting point.

    Only a starting point: for a ``G`` that is not positive definite the least-squares
    solution is used, and rows summing to about zero are left unnormalised.
    """
    import scipy.linalg as sla

    try:
        u = sla.cho_solve(sla.cho_factor(g, check_finite=False), a, check_finite=False)
    except np.linalg.LinAlgError:
        u = np.linalg.lstsq(g, a, rcond=None)[0]
    s = u.sum(axis=1, keepdims=True)
    return np.where(np.abs(s) > 1e-12, u / np.where(s == 0, 1.0, s), u)


class _Problem:
    """Sparse ``G``, ``A``, ``H = G^T G``, ``B = G^T A`` and the metric of one NSDMD problem."""

    def __init__(self, g: np.ndarray, a: np.ndarray):
        self.p = g.shape[0]
        self.g_sp = sp.csr_matrix(g)
        self.a_sp = sp.csr_matrix(a)
        self.h = (self.g_sp.T @ self.g_sp).tocsr()
        self.b = (self.g_sp.T @ self.a_sp).tocsr()
        self.h.sort_indices()
        self.b.sort_indices()
        self.norm_a2 = float(self.a_sp.multiply(self.a_sp).sum())
        # D = 2 |H| 1 >= 2 H (diagonal dominance); a row of zeros (G with a zero column)
        # gets weight 1 so that the step stays finite (the objective ignores that row)
        d = 2.0 * np.asarray(abs(self.h).sum(axis=1)).ravel()
        self.d = np.where(d > 0, d, 1.0)

    def h_at(self, rows, cols) -> np.ndarray:
        """Entries ``H[rows, cols]`` (arrays of equal shape)."""
        return self._at("h", rows, cols)

    def b_at(self, rows, cols) -> np.ndarray:
        return self._at("b", rows, cols)

    def _at(self, name: str, rows, cols) -> np.ndarray:
        m = getattr(self, name)
        if self.p**2 <= DENSE_GATHER_LIMIT:  # a dense copy makes the gather a plain index
            key = f"_{name}_dense"
            if not hasattr(self, key):
                setattr(self, key, m.toarray())
            return getattr(self, key)[rows, cols]
        return _lookup(m, np.ravel(rows), np.ravel(cols)).reshape(np.shape(rows))

    def initial_pattern(self, neighbour_tol: float) -> sp.csr_matrix:
        """Pairs with ``|G_ij| >= neighbour_tol sqrt(G_ii G_jj)``, plus the diagonal."""
        g = self.g_sp.tocoo()
        scale = np.sqrt(np.abs(self.g_sp.diagonal()))
        keep = np.abs(g.data) >= neighbour_tol * scale[g.row] * scale[g.col]
        pattern = sp.csr_matrix(
            (np.ones(int(keep.sum()), dtype=bool), (g.row[keep], g.col[keep])), shape=g.shape
        )
        pattern = (pattern + sp.eye(self.p, dtype=bool, format="csr")).tocsr()
        pattern.sort_indices()
        return pattern

    def tol(self, f: float, rtol: float, atol: float) -> float:
        return rtol * max(f, 0.0) + atol * self.norm_a2

    def full_gradient(self, k: sp.csr_matrix) -> sp.csr_matrix:
        """``2 G^T (G K - A)`` as a sparse matrix (exactly zero outside its pattern)."""
        return (2.0 * (self.g_sp.T @ (self.g_sp @ k - self.a_sp))).tocsr()


def _lookup(m: sp.csr_matrix, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Entries ``m[rows, cols]`` of a CSR matrix with sorted indices (0 where not stored)."""
    n = m.shape[1]
    keys = np.repeat(np.arange(m.shape[0], dtype=np.int64), np.diff(m.indptr)) * n + m.indices
    q = rows.astype(np.int64) * n + cols
    pos = np.minimum(np.searchsorted(keys, q), max(keys.size - 1, 0))
    hit = keys[pos] == q if keys.size else np.zeros(q.shape, dtype=bool)
    return np.where(hit, m.data[pos] if keys.size else 0.0, 0.0)


def _fista(step, evaluate, x0, tol_of, max_iter, check_every):
    """FISTA with gradient restarts; ``step(y, grad_y, tau) -> (x, tau)`` is the projected
    step in the metric. ``evaluate(x, need_gap) -> (grad, f, gap)``.

    Returns ``(x, n_iter, gap, converged)``.
    """
    x = x0
    grad, f, gap = evaluate(x)
    if gap <= tol_of(f):
        return x, 0, gap, True
    y, gy, t, tau = x, grad, 1.0, None
    for it in range(1, max_iter + 1):
        if gy is None:
            gy = evaluate(y, need_gap=False)[0]
        x_new, tau = step(y, gy, tau)
        if np.vdot(gy, x_new - x) > 0:  # the step went uphill: drop the momentum
            t, y = 1.0, x_new
        else:
            t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            y = x_new + ((t - 1.0) / t_new) * (x_new - x)
            t = t_new
        x, gy = x_new, None
        if it % check_every == 0 or it == max_iter:
            grad, f, gap = evaluate(x)
            if y is x:
                gy = grad
            if gap <= tol_of(f):
                return x, it, gap, True
    return x, max_iter, gap, False


class _LocalSet:
    """Unknowns ``K_ij`` on a sparsity pattern, in a flat vector with two padded views.

    ``x`` has ``nnz + 1`` entries (the last is a padding slot, kept at 0). ``row_idx``
    ``(P, s_r)`` indexes it by rows of ``K`` (for the projection); ``col_idx`` ``(P, s_c)``
    by columns, with the blocks ``H[S_j, S_j]`` (for the gradient), built on first use.
    """

    def __init__(self, problem: _Problem, pattern: sp.csr_matrix):
        self.problem = problem
        self.pattern = pattern
        self.nnz = nnz = pattern.nnz
        self.rows = np.repeat(np.arange(problem.p), np.diff(pattern.indptr))
        self.cols = pattern.indices.copy()
        self.row_idx, self.row_pad = _padded(pattern.indptr, np.arange(nnz), nnz)
        self.d_flat = np.append(problem.d[self.rows], 1.0)
        self.norm_a2 = problem.norm_a2
        self.h_blocks = None

    def _build_blocks(self) -> None:
        p, nnz = self.problem.p, self.nnz
        order = np.lexsort((self.rows, self.cols))  # column-major order of the entries
        col_ptr = np.concatenate([[0], np.cumsum(np.bincount(self.cols, minlength=p))])
        self.col_idx, col_pad = _padded(col_ptr, order, nnz)
        col_rows = np.where(col_pad, 0, self.rows[np.minimum(self.col_idx, nnz - 1)])
        valid = ~col_pad
        mask = valid[:, :, None] & valid[:, None, :]
        r1 = np.broadcast_to(col_rows[:, :, None], mask.shape)
        r2 = np.broadcast_to(col_rows[:, None, :], mask.shape)
        self.h_blocks = np.where(mask, self.problem.h_at(r1, r2), 0.0)
        jj = np.broadcast_to(np.arange(p)[:, None], col_rows.shape)
        self.b_cols = np.where(valid, self.problem.b_at(col_rows, jj), 0.0)

    def from_dense(self, k: np.ndarray) -> np.ndarray:
        """Project the entries of ``k`` on the pattern onto the (restricted) constraint set."""
        v = np.append(k[self.rows, self.cols], 0.0)
        return self.project(v, None)[0]

    def project(self, z: np.ndarray, tau):
        v = z[self.row_idx]
        v[self.row_pad] = -np.inf
        xr, tau = project_rows_to_simplex(v, tau)
        x = np.empty(self.nnz + 1)
        x[self.row_idx] = xr
        x[-1] = 0.0
        return x, tau

    def evaluate(self, x: np.ndarray, need_gap: bool = True):
        if self.h_blocks is None:
            self._build_blocks()
        kc = x[self.col_idx]
        hk = np.matmul(self.h_blocks, kc[:, :, None])[:, :, 0]
        grad = np.empty(self.nnz + 1)
        grad[self.col_idx] = 2.0 * (hk - self.b_cols)
        grad[-1] = 0.0
        if not need_gap:
            return grad, None, None
        f = float(np.sum(kc * (hk - 2.0 * self.b_cols))) + self.norm_a2
        gr = grad[self.row_idx]
        gr[self.row_pad] = np.inf
        gap = float(np.dot(x, grad) - gr.min(axis=1).sum())
        return grad, f, gap

    def to_sparse(self, x: np.ndarray) -> sp.csr_matrix:
        p = self.problem.p
        return sp.csr_matrix((x[:-1], self.pattern.indices, self.pattern.indptr), shape=(p, p))


def _padded(ptr: np.ndarray, values: np.ndarray, pad: int):
    """Ragged rows ``values[ptr[i]:ptr[i+1]]`` as a padded array and its padding mask."""
    counts = np.diff(ptr)
    width = max(int(counts.max()), 1)
    a = np.arange(width)[None, :]
    pad_mask = a >= counts[:, None]
    idx = np.where(pad_mask, 0, ptr[:-1, None] + a)
    out = np.where(pad_mask, pad, values[np.minimum(idx, values.size - 1)])
    return out, pad_mask


def _solve_local(problem, pattern, k0, rtol, atol, max_iter, max_rounds, check_every, progress):
    """Working-set rounds: solve on ``pattern``, certify on the full problem, grow, repeat.

    Returns ``((K, n_iter, gap, certified, n_unknowns), n_rounds, solver)``.
    """
    n_iter, k_start = 0, k0
    tol_of = lambda f: problem.tol(f, rtol, atol)  # noqa: E731
    for rnd in range(1, max_rounds + 1):
        ws = _LocalSet(problem, pattern)
        x = ws.from_dense(k_start)
        it = 0
        if rnd > 1 or not _certified(problem, ws.to_sparse(x), pattern, tol_of)[0]:
            # (the first round starts with the certificate of the start: often enough for
            # a flow that barely moves, and it costs two sparse products)

            def step(y, gy, tau, ws=ws):
                return ws.project(y - gy / ws.d_flat, tau)

            x, it, _, _ = _fista(step, ws.evaluate, x, tol_of, max_iter - n_iter, check_every)
        n_iter += it
        k_sp = ws.to_sparse(x)
        ok, gap, tol, add, far_part = _certified(problem, k_sp, pattern, tol_of)
        if progress:
            print(
                f"  nsdmd round {rnd}: {ws.nnz} unknowns, {it} iterations, full gap "
                f"{gap:.3g} (tol {tol:.3g}), {add.nnz} entries to add"
            )
        if ok:
            return (k_sp.toarray(), n_iter, gap, True, ws.nnz), rnd, "apg-local"
        if n_iter >= max_iter or rnd == max_rounds:
            return (k_sp.toarray(), n_iter, gap, False, ws.nnz), rnd, "apg-local"
        if add.nnz:
            pattern = (pattern + add).astype(bool).tocsr()
            pattern.sort_indices()
        if far_part > 0.5 * tol or not _local_pays(pattern):
            # the optimum spreads mass where the gradient is exactly zero, or the working
            # set is no longer sparse: finish with the dense iteration from here
            state = _solve_dense(problem, k_sp.toarray(), rtol, atol, max_iter, check_every, n_iter)
            return state, rnd + 1, "apg-local+dense"
        k_start = k_sp.toarray()  # with no new entries the restricted solve resumes
    raise AssertionError("unreachable")


def _certified(problem, k_sp, pattern, tol_of):
    """``(ok, gap, tol, add, far_part)`` of the full problem at ``k_sp``."""
    f = nsdmd_objective(problem.g_sp, problem.a_sp, k_sp) ** 2
    gap, add, far_part = _full_certificate(problem.full_gradient(k_sp), k_sp, pattern)
    tol = tol_of(f)
    return gap <= tol, gap, tol, add, far_part


def _full_certificate(grad: sp.csr_matrix, k: sp.csr_matrix, pattern: sp.csr_matrix):
    """Frank-Wolfe gap of the full problem at ``k`` (rows on the simplex), from its sparse
    gradient ``grad`` (exactly zero where not stored).

    Returns ``(gap, add, far_part)``: ``add`` marks the stored entries outside the support
    of ``k`` whose gradient is below the row's multiplier (moving mass there lowers the
    objective), and ``far_part`` is the part of the gap due to entries with zero gradient.
    """
    p = k.shape[0]
    rows_k, cols_k = _coo(k)
    # the row multiplier estimate: K-weighted mean gradient (rows of K sum to one)
    tau = np.bincount(rows_k, weights=k.data * _lookup(grad, rows_k, cols_k), minlength=p)
    stored = np.diff(grad.indptr)
    rows_g = np.repeat(np.arange(p), stored)
    gmin = np.full(p, np.inf)
    np.minimum.at(gmin, rows_g, grad.data)
    incomplete = stored < p
    row_min = np.where(incomplete, np.minimum(gmin, 0.0), gmin)
    gap = float(np.sum(tau - row_min))
    far_part = float(np.sum(np.where(incomplete, np.clip(np.minimum(gmin, tau), 0.0, None), 0.0)))
    enter = grad.data < tau[rows_g] - 1e-12 * np.abs(tau[rows_g])
    add = sp.csr_matrix(
        (np.ones(int(enter.sum()), dtype=bool), (rows_g[enter], grad.indices[enter])), shape=(p, p)
    )
    add = (add.astype(np.int8) - add.multiply(pattern).astype(np.int8)) > 0
    return gap, add.tocsr(), far_part


def _coo(m: sp.csr_matrix):
    return np.repeat(np.arange(m.shape[0]), np.diff(m.indptr)), m.indices


def _solve_dense(problem, k0, rtol, atol, max_iter, check_every, n_iter):
    """The same iteration on full matrices (BLAS products, sort-based projection)."""
    h = problem.h.toarray()
    b = problem.b.toarray()
    d = problem.d[:, None]
    norm_a2 = problem.norm_a2

    def evaluate(k, need_gap=True):
        hk = h @ k
        grad = 2.0 * (hk - b)
        if not need_gap:
            return grad, None, None
        f = float(np.sum(k * (hk - 2.0 * b))) + norm_a2
        gap = float(np.sum(k * grad) - grad.min(axis=1).sum())
        return grad, f, gap

    def step(y, gy, tau):
        return project_rows_to_simplex(y - gy / d, method="sort")

    x0 = project_rows_to_simplex(np.asarray(k0, dtype=float), method="sort")[0]
    tol_of = lambda f: problem.tol(f, rtol, atol)  # noqa: E731
    x, it, gap, ok = _fista(step, evaluate, x0, tol_of, max(max_iter - n_iter, 1), check_every)
    return x, n_iter + it, gap, ok, problem.p**2
