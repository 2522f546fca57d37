"""Transitions ``(x, u, x')`` as data: designed snapshots, logged drives, and what they cover.

A *transition* is one state ``x``, the control ``u`` held over a step of ``dt`` seconds and
the state ``y`` at its end. Designed snapshots (:class:`pfnav.world.dynamics.SnapshotData`: every
sample stepped with ``u = 0`` and with ``u = e_j``) are one kind; logs of drives under
whatever controls a driver or policy chose are the other (:func:`load_drive_log`). The
estimators here take any transitions:

* :func:`local_affine_velocities`: ``V(c_k, u) = f(c_k) + g(c_k) u`` at every centre by
  kernel-weighted local linear regression of ``(y - x) / dt`` on ``[1, u]``, in the layout
  of :func:`pfnav.learning.markov.centre_velocities` (on designed data the two agree to round-off);
* :func:`control_affine_edmd`: ``psi(y) ~ (K0 + sum_j u_j Kj)^T psi(x)``, the EDMD
  regression on the control (on designed data: today's EDMD fit);
* :func:`diffusion_from_transitions`: the second moment of the displacement residuals per
  centre after a local regression on the state and the control, a diffusion coefficient
  ``D = s(c_k)^2 / 2`` per centre and coordinate;
* :func:`coverage`: effective sample count and control spread per centre, and the mask of
  centres with enough data (the policy is documented there).

Drive-log layout (CSV or NPZ), one row per logged instant::

    episode   t     <state columns ...>   <control columns ...>
    0         0.00  x1 x2 th              u1 u2
    0         0.01  ...

``episode`` labels a drive (any integers; rows of one episode need not be contiguous, their
order in the file is kept), ``t`` is the time in seconds (strictly increasing within an
episode), the control in a row is the one held from that row's ``t`` to the next row's.
The last row of an episode ends it (its control is unused). An NPZ log holds one 1-D array
per column under the column's name. Periodic state coordinates (the Dubins heading) are
wrapped into the domain.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.linalg as sla
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.io import atomic_path, save_npz_atomic
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.world.dynamics import SnapshotData
from pfnav.world.sets import Box

#: window entries per chunk of :func:`diffusion_from_transitions` (memory: 2 x 8 a^2 bytes each)
_CHUNK = 50_000
#: smallest eigenvalue ratio of a window's scaled normal matrix that counts as full rank
RANK_TOLERANCE = 1e-12
#: fewest transitions a log must hold (fewer cannot determine any operator)
MIN_TRANSITIONS = 10
#: relative spread of ``dt`` below which a log counts as one fixed time step (EDMD needs one)
DT_TOLERANCE = 1e-9


def wrap_difference(step: np.ndarray, domain: Box) -> np.ndarray:
    """``step`` (shape ``(N, n)``) with periodic coordinates' differences taken on the
    circle, in ``[-period/2, period/2)``."""
    step = np.array(step, dtype=float, copy=True)
    for i in domain.periodic:
        period = domain.widths[i]
        step[:, i] = (step[:, i] + period / 2) % period - period / 2
    return step


@dataclass(frozen=True)
class Transitions:
    """One-step transitions ``x -> y`` under the control ``u`` held for ``dt``.

    Attributes
    ----------
    x : ndarray (N, n)      states at the start of each step
    u : ndarray (N, m)      control held over the step
    y : ndarray (N, n)      states at its end
    dt : ndarray (N,)       step lengths, seconds (> 0)
    """

    x: np.ndarray
    u: np.ndarray
    y: np.ndarray
    dt: np.ndarray

    def __post_init__(self):
        x = np.asarray(self.x, dtype=float)
        u = np.asarray(self.u, dtype=float)
        y = np.asarray(self.y, dtype=float)
        dt = np.asarray(self.dt, dtype=float)
        if dt.ndim == 0:
            dt = np.full(x.shape[0] if x.ndim == 2 else 0, float(dt))
        if x.ndim != 2 or y.shape != x.shape:
            raise InputError(f"x has shape {x.shape} and y {y.shape}; expected equal (N, n)")
        if u.ndim != 2 or u.shape[0] != x.shape[0]:
            raise InputError(f"u has shape {u.shape}; expected ({x.shape[0]}, m)")
        if dt.shape != (x.shape[0],):
            raise InputError(f"dt has shape {dt.shape}; expected ({x.shape[0]},)")
        for name, arr in (("x", x), ("u", u), ("y", y), ("dt", dt)):
            if not np.all(np.isfinite(arr)):
                row = int(np.flatnonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(1))[0])
                raise InputError(
                    f"transition {row} has a non-finite {name} ({arr[row]!r}); expected finite values"
                )
        if np.any(dt <= 0):
            row = int(np.flatnonzero(dt <= 0)[0])
            raise InputError(f"transition {row} has dt={float(dt[row]):g}; expected dt > 0")
        for name, arr in (("x", x), ("u", u), ("y", y), ("dt", dt)):
            object.__setattr__(self, name, arr)

    @property
    def n_transitions(self) -> int:
        return self.x.shape[0]

    @property
    def state_dim(self) -> int:
        return self.x.shape[1]

    @property
    def control_dim(self) -> int:
        return self.u.shape[1]

    def velocity(self, domain: Box) -> np.ndarray:
        """Mean velocity over each step, ``(y - x) / dt`` (periodic differences on the
        circle), shape ``(N, n)``."""
        return wrap_difference(self.y - self.x, domain) / self.dt[:, None]

    @classmethod
    def from_snapshots(cls, data: SnapshotData) -> Transitions:
        """The designed flows as transitions: ``(x_i, 0, y_0i)`` then ``(x_i, e_j, y_ji)``
        for ``j = 1..m``, ``N = (m + 1) Q``."""
        flows, q, _ = data.y.shape
        m = flows - 1
        u = np.zeros((flows, q, m))
        for j in range(1, flows):
            u[j, :, j - 1] = 1.0
        return cls(
            x=np.tile(data.x, (flows, 1)),
            u=u.reshape(flows * q, m),
            y=data.y.reshape(flows * q, -1),
            dt=np.full(flows * q, float(data.dt)),
        )

    def concatenate(self, other: Transitions) -> Transitions:
        return Transitions(
            np.vstack([self.x, other.x]),
            np.vstack([self.u, other.u]),
            np.vstack([self.y, other.y]),
            np.concatenate([self.dt, other.dt]),
        )


# -- drive logs ------------------------------------------------------------------------------
@dataclass(frozen=True)
class DriveLog:
    """Logged drives in the documented layout (module docstring), one row per instant.

    Attributes
    ----------
    episode : ndarray (R,) of int
    t : ndarray (R,)
    states : ndarray (R, n)
    controls : ndarray (R, m)
    """

    episode: np.ndarray
    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray

    def columns(self, state_columns: Sequence[str], control_columns: Sequence[str]) -> dict:
        """The log as named columns (what :func:`save_drive_log` writes)."""
        if len(state_columns) != self.states.shape[1]:
            raise InputError(
                f"{len(state_columns)} state column names for {self.states.shape[1]} coordinates"
            )
        if len(control_columns) != self.controls.shape[1]:
            raise InputError(
                f"{len(control_columns)} control column names for {self.controls.shape[1]} controls"
            )
        cols = {"episode": self.episode, "t": self.t}
        cols.update({c: self.states[:, i] for i, c in enumerate(state_columns)})
        cols.update({c: self.controls[:, j] for j, c in enumerate(control_columns)})
        return cols


def save_drive_log(path, log: DriveLog, state_columns, control_columns) -> None:
    """Write ``log`` atomically as CSV (``.csv``) or NPZ (``.npz``) in the documented layout."""
    path = Path(path)
    cols = log.columns(state_columns, control_columns)
    if path.suffix == ".npz":
        save_npz_atomic(path, **cols)
    elif path.suffix == ".csv":
        with atomic_path(path, ".csv") as tmp:
            pd.DataFrame(cols).to_csv(tmp, index=False, float_format="%.17g")
    else:
        raise InputError(f"drive log {str(path)!r}; expected a .csv or .npz file")


def _read_columns(path: Path, names: Sequence[str]) -> dict:
    if not path.exists():
        raise InputError(f"drive log {str(path)!r} does not exist; expected a .csv or .npz file")
    if path.suffix == ".npz":
        with np.load(path) as f:
            have = set(f.files)
            missing = [c for c in names if c not in have]
            if missing:
                raise InputError(
                    f"drive log {str(path)!r} has no column(s) {missing}; it has {sorted(have)}"
                )
            cols = {c: np.asarray(f[c]).ravel() for c in names}
    elif path.suffix == ".csv":
        frame = pd.read_csv(path)
        missing = [c for c in names if c not in frame.columns]
        if missing:
            raise InputError(
                f"drive log {str(path)!r} has no column(s) {missing}; it has {list(frame.columns)}"
            )
        cols = {c: frame[c].to_numpy() for c in names}
    else:
        raise InputError(f"drive log {str(path)!r}; expected a .csv or .npz file")
    lengths = {c: v.size for c, v in cols.items()}
    if len(set(lengths.values())) != 1:
        raise InputError(f"drive log {str(path)!r} has columns of different lengths {lengths}")
    for c, v in cols.items():
        try:
            cols[c] = v.astype(float)
        except (TypeError, ValueError) as exc:
            raise InputError(f"column {c!r} of {str(path)!r} is not numeric") from exc
    return cols


def load_drive_log(
    path,
    state_columns: Sequence[str],
    control_columns: Sequence[str],
    domain: Box,
    min_transitions: int = MIN_TRANSITIONS,
) -> Transitions:
    """Read a drive log (layout: module docstring) and return its transitions.

    Consecutive rows ``r, r+1`` of one episode give ``(x_r, u_r, x_{r+1}, t_{r+1} - t_r)``.

    Raises
    ------
    InputError
        naming the row: a non-finite value, a non-integer episode label, time not
        increasing within an episode, a state outside ``domain`` (periodic coordinates
        are wrapped, never outside), or fewer than ``min_transitions`` transitions.
    """
    path = Path(path)
    state_columns, control_columns = list(state_columns), list(control_columns)
    if len(state_columns) != domain.dim:
        raise InputError(
            f"{len(state_columns)} state columns {state_columns}; expected {domain.dim} "
            "for this domain"
        )
    if not control_columns:
        raise InputError("no control columns; expected at least one")
    cols = _read_columns(path, ["episode", "t", *state_columns, *control_columns])
    for c, v in cols.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise InputError(
                f"drive log {str(path)!r}: row {int(bad[0])} has {c} = {float(v[bad[0]])}; "
                "expected finite values"
            )
    episode = cols["episode"]
    if np.any(episode != np.round(episode)):
        row = int(np.flatnonzero(episode != np.round(episode))[0])
        raise InputError(
            f"drive log {str(path)!r}: row {row} has episode = {float(episode[row])}; expected an integer"
        )
    t = cols["t"]
    states = np.column_stack([cols[c] for c in state_columns])
    controls = np.column_stack([cols[c] for c in control_columns])
    outside = ~domain.contains(states)
    if np.any(outside):
        row = int(np.flatnonzero(outside)[0])
        raise InputError(
            f"drive log {str(path)!r}: row {row} has state {states[row].tolist()} outside the "
            f"domain [{', '.join(f'{lo:g}..{hi:g}' for lo, hi in zip(domain.lower, domain.upper, strict=True))}]"
        )
    states = domain.wrap(states)
    order = np.argsort(episode, kind="stable")  # episodes grouped, file order kept within
    ep, t_o = episode[order], t[order]
    same = ep[1:] == ep[:-1]
    backwards = same & (np.diff(t_o) <= 0)
    if np.any(backwards):
        k = int(np.flatnonzero(backwards)[0])
        raise InputError(
            f"drive log {str(path)!r}: in episode {int(ep[k])} time goes from t = {float(t_o[k]):.6g} "
            f"(row {int(order[k])}) to t = {float(t_o[k + 1]):.6g} (row {int(order[k + 1])}); expected "
            "strictly increasing times within an episode"
        )
    start, end = order[:-1][same], order[1:][same]
    if start.size < min_transitions:
        raise InputError(
            f"drive log {str(path)!r} holds {start.size} transitions; expected at least "
            f"{min_transitions}"
        )
    return Transitions(x=states[start], u=controls[start], y=states[end], dt=t[end] - t[start])


# -- kernel windows --------------------------------------------------------------------------
def _check(basis: GaussianRBFGrid, transitions: Transitions, bandwidth: float) -> None:
    if transitions.state_dim != basis.dim:
        raise InputError(
            f"transitions have {transitions.state_dim} state coordinates; expected "
            f"{basis.dim} for this basis"
        )
    if not (np.isfinite(bandwidth) and 0 < bandwidth <= 1):
        raise InputError(f"bandwidth={bandwidth!r}; expected 0 < bandwidth <= 1 (units of sigma)")


def kernel_windows(basis: GaussianRBFGrid, x: np.ndarray, bandwidth: float) -> sp.csr_matrix:
    """Window weights ``K_k(x_i) = psi_k(x_i) ** (1 / bandwidth**2)`` (a Gaussian of width
    ``bandwidth * sigma``, as :func:`pfnav.learning.markov.centre_velocities`), shape ``(P, N)``."""
    win = basis.evaluate(x).T.tocsr()
    if bandwidth != 1.0:
        win.data **= 1.0 / bandwidth**2
    return win


def _local_moments(win: sp.csr_matrix, u: np.ndarray):
    """Weighted moments of the regressors ``z = [1, u]`` in every window:
    ``S[k] = sum_i K_k(x_i) z_i z_i^T``, shape ``(P, m+1, m+1)``."""
    z = np.column_stack([np.ones(u.shape[0]), u])
    a = z.shape[1]
    prods = (z[:, :, None] * z[:, None, :]).reshape(-1, a * a)
    return np.asarray(win @ prods).reshape(-1, a, a), z


@dataclass(frozen=True)
class Coverage:
    """How well the data determine the local regression at every centre.

    Attributes
    ----------
    effective_samples : ndarray (P,)
        ``sum_i K_k(x_i)``: the samples in the window, each counted by its weight (1 at the
        centre; a sample ``bandwidth * sigma`` out counts 0.61, 2 of them out 0.14), so
        that samples far from the centre cannot make up for none near it.
    control_spread : ndarray (P,)
        Smallest eigenvalue of the window's weighted covariance of ``u`` (control units
        squared): 0 when the controls seen there do not span every direction, so ``g``
        cannot be told from ``f``.
    covered : ndarray (P,) of bool
        ``effective_samples >= min_samples`` and ``control_spread >= min_spread``.
    min_samples, min_spread : float
        The thresholds applied.
    """

    effective_samples: np.ndarray
    control_spread: np.ndarray
    covered: np.ndarray
    min_samples: float
    min_spread: float

    @property
    def n_uncovered(self) -> int:
        return int(np.count_nonzero(~self.covered))

    def report(self, basis: GaussianRBFGrid, limit: int = 5) -> str:
        """One line per uncovered centre (at most ``limit``), for logs and summaries."""
        bad = np.flatnonzero(~self.covered)
        lines = [
            f"{bad.size} of {self.covered.size} centres have too little data "
            f"(effective samples < {self.min_samples:g} or control spread < {self.min_spread:g})"
        ]
        for k in bad[:limit]:
            lines.append(
                f"  centre {k} at {np.round(basis.centres[k], 3).tolist()}: "
                f"{self.effective_samples[k]:.1f} effective samples, control spread "
                f"{self.control_spread[k]:.3g}"
            )
        return "\n".join(lines)


#: default coverage policy: a window needs this many effective samples ...
MIN_EFFECTIVE_SAMPLES = 10.0
#: ... and this smallest control variance (relative to the largest squared control seen)
MIN_CONTROL_SPREAD = 1e-3


def coverage(
    basis: GaussianRBFGrid,
    transitions: Transitions,
    bandwidth: float = 1.0,
    min_samples: float = MIN_EFFECTIVE_SAMPLES,
    min_spread: float | None = None,
) -> Coverage:
    """Effective sample count and control spread per centre, and the covered mask.

    Policy: a centre is *covered* when its window holds at least ``min_samples`` effective
    samples (a local regression on ``m + 1`` regressors from fewer is noise; see
    :class:`Coverage`) and the
    controls seen there vary in every direction (``control_spread >= min_spread``; default
    ``MIN_CONTROL_SPREAD`` x the largest ``u_j^2`` in the data). Uncovered centres are
    unknown: :func:`local_affine_velocities` returns NaN there and the program must keep
    them out (their mask is ``~covered``); nothing is filled in silently.
    """
    _check(basis, transitions, bandwidth)
    if not (np.isfinite(min_samples) and min_samples >= 0):
        raise InputError(f"min_samples={min_samples!r}; expected a number >= 0")
    if min_spread is None:
        min_spread = MIN_CONTROL_SPREAD * float(np.max(transitions.u**2, initial=0.0))
    win = kernel_windows(basis, transitions.x, bandwidth)
    w1 = np.asarray(win.sum(axis=1)).ravel()
    n_eff = w1
    s, _ = _local_moments(win, transitions.u)
    spread = np.zeros(basis.size)
    seen = w1 > 0
    mean = s[seen, 0, 1:] / w1[seen, None]
    cov = s[seen, 1:, 1:] / w1[seen, None, None] - mean[:, :, None] * mean[:, None, :]
    spread[seen] = np.linalg.eigvalsh(cov)[:, 0]
    covered = (n_eff >= min_samples) & (spread >= min_spread)
    return Coverage(n_eff, spread, covered, float(min_samples), float(min_spread))


# -- the control-affine velocity field by local linear regression ----------------------------
def _local_fit(basis, transitions, bandwidth, covered):
    """Coefficients ``beta[k] = (a_k, B_k)`` (shape ``(P, m+1, n)``) of the weighted least
    squares ``V_i ~ a + B u_i`` in every covered window (NaN elsewhere), the windows, and
    the regressors."""
    win = kernel_windows(basis, transitions.x, bandwidth)
    s, z = _local_moments(win, transitions.u)
    vel = transitions.velocity(basis.domain)
    a, n = z.shape[1], basis.dim
    rhs = np.asarray(win @ (z[:, :, None] * vel[:, None, :]).reshape(-1, a * n)).reshape(-1, a, n)
    beta = np.full((basis.size, a, n), np.nan)
    ok = np.flatnonzero(covered)
    beta[ok] = np.linalg.solve(s[ok], rhs[ok])
    return beta, win, z, s


def _checked_coverage(basis, transitions, bandwidth, covered) -> np.ndarray:
    """The inputs checked and ``covered`` as a boolean mask of shape ``(P,)`` (default:
    :func:`coverage` with its default policy)."""
    _check(basis, transitions, bandwidth)
    if covered is None:
        covered = coverage(basis, transitions, bandwidth).covered
    covered = np.asarray(covered, dtype=bool)
    if covered.shape != (basis.size,):
        raise InputError(f"covered has shape {covered.shape}; expected ({basis.size},)")
    return covered


def local_affine_velocities(
    basis: GaussianRBFGrid,
    transitions: Transitions,
    bandwidth: float = 1.0,
    covered: np.ndarray | None = None,
) -> np.ndarray:
    """Control-affine velocities at the centres by local linear regression, ``(m+1, P, n)``.

    In the window ``K_k = psi_k ** (1 / bandwidth**2)`` of every centre, the weighted least
    squares fit of ``(y_i - x_i) / dt_i ~ a_k + B_k u_i`` (periodic differences on the
    circle) gives ``f(c_k) ~ a_k`` and ``g(c_k) ~ B_k``. Returned in the layout of
    :func:`pfnav.learning.markov.centre_velocities`: ``out[0, k] = a_k`` (``u = 0``) and
    ``out[j, k] = a_k + B_k e_j``. With the designed flows (every sample stepped with
    ``u = 0`` and ``u = e_j``) the model is saturated and the fit is the per-flow kernel
    mean, i.e. ``centre_velocities`` exactly.

    ``covered`` (shape ``(P,)``, default: :func:`coverage` with its default policy) selects
    the centres to fit; every other centre is NaN (unknown, to be kept out of the program).
    """
    covered = _checked_coverage(basis, transitions, bandwidth, covered)
    beta, _, _, _ = _local_fit(basis, transitions, bandwidth, covered)
    out = np.empty((transitions.control_dim + 1, basis.size, basis.dim))
    out[0] = beta[:, 0]
    out[1:] = beta[None, :, 0] + beta[:, 1:].transpose(1, 0, 2)
    return out


def diffusion_from_transitions(
    basis: GaussianRBFGrid,
    transitions: Transitions,
    bandwidth: float = 1.0,
    covered: np.ndarray | None = None,
) -> np.ndarray:
    """Diffusion coefficients ``D`` per centre and coordinate, shape ``(P, n)``.

    For ``dx = (f + g u) dt + s(x) dW`` (Ito), ``D = E[(dx - V dt)^2] / (2 dt) = s^2 / 2``.
    In the window ``K_k`` of each centre the drift is removed by the weighted regression of
    ``(y - x) / dt`` on ``z = [1, u, d, u (x) d]``, ``d = (x - c_k) / spacing`` (periodic
    differences wrapped): first order in the state and the control (on ``[1, u]`` alone the
    drift's change across the window stayed in ``D``; docs/method.md). Then
    ``D_k = sum_i K_ki e_i^2 / dt_i / (2 sum_i K_ki (1 - h_ki))``, ``e_i`` the residual
    displacement, ``h_ki`` the leverage (the degrees-of-freedom correction). NaN at
    uncovered centres and where the window cannot determine the regression
    (rank-deficient, or fewer degrees of freedom than regressors).
    """
    covered = _checked_coverage(basis, transitions, bandwidth, covered)
    win = kernel_windows(basis, transitions.x, bandwidth).tocsr()
    # homoscedastic form step / sqrt(dt) = sqrt(dt) z beta + s xi: any mix of step lengths
    sq = np.sqrt(transitions.dt)
    resp = wrap_difference(transitions.y - transitions.x, basis.domain) / sq[:, None]
    n, a = basis.dim, (1 + transitions.control_dim) * (1 + basis.dim)
    s1, s2 = np.zeros((2, basis.size, a, a))  # sum K z z^T, sum K^2 z z^T (leverages)
    rhs, vv = np.zeros((basis.size, a, n)), np.zeros((basis.size, n))  # sum K z v^T, K v^2
    rows = np.flatnonzero(covered)
    counts = np.diff(win.indptr)
    # moments from batched window entries (a^2 products each: chunks of ~_CHUNK entries)
    for ks in np.array_split(rows, max(1, int(np.ceil(counts[rows].sum() / _CHUNK)))):
        sub = win[ks]
        owner = np.repeat(np.arange(ks.size), np.diff(sub.indptr))
        i, w = sub.indices, sub.data
        d = wrap_difference(transitions.x[i] - basis.centres[ks[owner]], basis.domain)
        uk = np.column_stack([np.ones(i.size), transitions.u[i]])
        z = uk[:, :, None] * np.column_stack([np.ones(i.size), d / basis.spacing])[:, None, :]
        z = z.reshape(-1, a) * sq[i, None]
        seg = sp.csr_matrix((np.ones(i.size), (owner, np.arange(i.size))), (ks.size, i.size))
        zz = (z[:, :, None] * z[:, None, :]).reshape(-1, a * a)
        s1[ks] = (seg @ (w[:, None] * zz)).reshape(-1, a, a)
        s2[ks] = (seg @ ((w * w)[:, None] * zz)).reshape(-1, a, a)
        rhs[ks] = (
            seg @ (w[:, None, None] * z[:, :, None] * resp[i][:, None, :]).reshape(-1, a * n)
        ).reshape(-1, a, n)
        vv[ks] = seg @ (w[:, None] * resp[i] ** 2)
    out = np.full((basis.size, n), np.nan)
    scale = np.sqrt(np.maximum(np.einsum("kaa->ka", s1[rows]), 1e-300))
    eig = np.linalg.eigvalsh(s1[rows] / (scale[:, :, None] * scale[:, None, :]))
    ok = rows[(counts[rows] >= a) & (eig[:, 0] > RANK_TOLERANCE * eig[:, -1])]
    beta = np.linalg.solve(s1[ok], rhs[ok])
    rss = vv[ok] - np.einsum("kan,kan->kn", rhs[ok], beta)
    dof = np.asarray(win[ok].sum(axis=1)).ravel()
    dof -= np.trace(np.linalg.solve(s1[ok], s2[ok]), axis1=1, axis2=2)
    good = dof >= a
    out[ok[good]] = np.maximum(rss[good], 0.0) / (2 * dof[good, None])
    return out


# -- EDMD with the control as a regressor ----------------------------------------------------
@dataclass(frozen=True)
class ControlAffineKoopman:
    """``psi(y)^T ~ psi(x)^T (K0 + sum_j u_j Kj)`` for one step of ``dt``.

    Attributes
    ----------
    koopman : ndarray (m+1, P, P)
        ``koopman[0] = K0`` and ``koopman[j] = Kj`` (Koopman matrices in the row layout of
        :mod:`pfnav.learning.operators`: ``U = G^{-1} A``).
    dt : float
    """

    koopman: np.ndarray
    dt: float

    @property
    def pf(self) -> np.ndarray:
        """Perron-Frobenius matrices of the flows ``u = 0`` and ``u = e_j``, ``(m+1, P, P)``,
        as :attr:`pfnav.learning.operators.TransferOperators.pf`: ``K0^T`` and ``(K0 + Kj)^T``."""
        k0 = self.koopman[0]
        return np.stack([k0.T] + [(k0 + kj).T for kj in self.koopman[1:]])


def control_affine_edmd(
    basis: GaussianRBFGrid, transitions: Transitions, regularization: float = 0.0
) -> ControlAffineKoopman:
    """EDMD regression on the control: least squares of ``Psi(Y) ~ [Psi(X), u_1 Psi(X), ...,
    u_m Psi(X)] [K0; K1; ...; Km]`` over all transitions.

    The normal matrix is ``(m+1) P`` square, blocks ``Psi^T diag(u_a u_b) Psi / N``
    (``u_0 = 1``), factorised once by Cholesky (``regularization`` as
    :func:`pfnav.learning.operators.factor_gram`, relative to its trace). On the designed flows the
    model is saturated, so ``K0 = G^{-1} A_0`` and ``K0 + Kj = G^{-1} A_j``: today's EDMD
    fit. The operator is one step of a fixed ``dt``: a log whose steps differ raises.
    """
    from pfnav.learning.operators import factor_gram

    if transitions.state_dim != basis.dim:
        raise InputError(
            f"transitions have {transitions.state_dim} state coordinates; expected {basis.dim}"
        )
    dt = transitions.dt
    if np.ptp(dt) > DT_TOLERANCE * dt.max():
        raise InputError(
            f"transition steps dt range over [{dt.min():g}, {dt.max():g}]; expected one fixed "
            "dt for an EDMD operator (resample the log, or use local_affine_velocities)"
        )
    n, p, m = transitions.n_transitions, basis.size, transitions.control_dim
    psi_x = basis.evaluate(transitions.x)
    psi_y = basis.evaluate(transitions.y)
    z = np.column_stack([np.ones(n), transitions.u])
    a = m + 1
    gram = np.empty((a * p, a * p))
    rhs = np.empty((a * p, p))
    for i in range(a):
        left = sp.diags(z[:, i]) @ psi_x
        rhs[i * p : (i + 1) * p] = (left.T @ psi_y).toarray() / n
        for j in range(i, a):
            blk = (left.T @ (sp.diags(z[:, j]) @ psi_x)).toarray() / n
            gram[i * p : (i + 1) * p, j * p : (j + 1) * p] = blk
            gram[j * p : (j + 1) * p, i * p : (i + 1) * p] = blk.T
    factor = factor_gram(gram, regularization)
    k = sla.cho_solve(factor, rhs, check_finite=False)
    return ControlAffineKoopman(k.reshape(a, p, p), float(dt[0]))
