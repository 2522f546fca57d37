"""Upwind Markov-chain generators learned from snapshot data, and the program on them.

Why this exists (a documented deviation from FORMULATION.md section 3, measured on the
paper's Example 2, the Dubins car): the A-NSDMD generators of Gaussian RBFs are
*central-difference-like*. A column of ``M1`` (mass at centre ``l`` driven forward) has
``+0.84`` one grid step downstream, ``-0.88`` one step upstream and ``-/+0.29`` two steps
out (measured, 18 x 18 x 8 RBFs): half of the off-diagonal mass is negative (sum of
negative / sum of positive entries = -0.99). The convex program exploits this: the
Liouville equation can be met by fluxes that move mass "through" centres with no density,
and the resulting feedback stalls (u1 = u2 = 0 at states the solution never visits) or
winds. Measured with the paper's method (A-NSDMD, 40 starts): at best 27 of 40 reached the
target, 2-4 collided; 4x the data (400k samples) changed nothing, so the error is the
operator's structure, not the sampling.

A transfer operator is a Markov operator: mass moves from a centre only to other centres,
so its generator has non-negative off-diagonal entries (it is Metzler) and columns that
sum to zero. NSDMD imposes exactly this (``K >= 0``, ``K 1 = 1``, which for small ``dt``
means a Metzler generator) but is far too slow at 2500 RBFs. This module builds the
cheapest generator with that structure from the same snapshot data:

1. **Velocities at the centres** (data-driven): for every flow ``j`` (``u = 0`` and
   ``u = e_j``), the Nadaraya-Watson estimate
   ``V_j(c_k) = sum_i K_k(x_i) (y_i - x_i) / dt / sum_i K_k(x_i)`` with a Gaussian window
   ``K_k`` of ``bandwidth`` x sigma (periodic coordinates' differences wrapped). It is the
   velocity averaged over the window, e.g. ``0.98 (cos th_k, sin th_k)`` for the Dubins car
   at bandwidth 0.5 (sigma_th = 0.39 rad).
2. **Upwind rates** on the grid of centres (:func:`upwind_generator`): mass at a centre
   moves to neighbouring centres at non-negative rates whose mean displacement per unit
   time is ``V`` exactly: per coordinate (donor cell, ``stencil="axis"``) or, in the
   position plane, onto the two neighbours of the 8-neighbour stencil that bracket ``V``
   (``stencil="diagonal"``, less sideways spread). This is the Markov-chain approximation
   of Kushner and Dupuis (first-order upwind). A move that would cross a face of the
   domain leaves the chain: that column then sums to minus the *outflow* rate.
3. **Signed controls** need both directions: ``u_j = (w_j+ - w_j-) / v`` with
   ``w_j+, w_j- >= 0``, the forward generator built from ``+V_j`` and the backward one
   from ``-V_j`` (for the Galerkin generator they would be each other's negative; for
   upwind rates they are not).

The model implements :class:`pfnav.learning.flow_terms.OperatorModel`; the program is the one of
:mod:`pfnav.program.problem` for every backend. On the chain ``v`` are the expected times spent in
the centres' cells (:mod:`pfnav.program.discretisation`, ``cells``), the source ``m`` is the mass of
h0 in each cell, and where mass can leave ``X`` or enter an obstacle it is counted:

    min   q_weight * q v + sum_k (sum_j R_j (w_jk+ + w_jk-)^2) / v_k
          + loss_penalty * (lost mass)
    s.t.  -(M0 v + sum_j Mj+ wj+ + Mj- wj-) = m        (rows of active centres)
          inflow into obstacle centres  <= collision_budget     (fraction of the mass)
          outflow through the faces     <= leak_budget
          d2 v <= gamma,   wj+ + wj- <= L_j v,   v, w+, w- >= 0
          curvature C: w1- = 0 and C (w2+ + w2-) <= w1+
          optional no-approach rows next to faces and obstacles (boundary_layers,
          obstacle_layers): nu . V(c_k) u_k <= 0

so ``|u_j| <= L_j`` and (with C) ``u1 >= 0``, ``|u2| <= u1 / C`` hold everywhere for the
ratio feedback by the same convex-combination argument. Measured on Example 2 (200 starts
x 4 seeds, same data and basis): without the curvature limit 200 of 200 reached in every
seed with 0 collisions (int b dt 0.63-0.65 simulated vs 0.70 predicted); with it 198-199
of 200 reached, 1 collision in 800 runs (0.67-0.74 vs 0.70).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.io import load_diagnostics, load_sparse, save_model_npz
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.flow_terms import Backend, FlowTerms, FluxBlock
from pfnav.learning.velocities import centre_velocities
from pfnav.world.dynamics import SnapshotData

METHOD = "upwind"


# -- the chain -------------------------------------------------------------------------------
STENCILS = ("axis", "diagonal")


def upwind_generator(
    basis: GaussianRBFGrid, velocity: np.ndarray, stencil: str = "diagonal"
) -> sp.csr_matrix:
    """Upwind generator of the velocity field ``velocity`` (shape ``(P, n)``) on the grid
    of centres, a ``(P, P)`` matrix acting on centre masses.

    In grid steps per second, ``z_i = V_i / d_i``. ``stencil="axis"`` (donor cell): along
    every coordinate a move of one step in the direction of ``z_i`` at rate ``|z_i|``.
    ``stencil="diagonal"``: in the position plane (coordinates 0 and 1) ``z`` is split onto
    the two neighbours of the 8-neighbour stencil that bracket its direction (the axis step
    of the larger component at rate ``| |z0| - |z1| |`` and the diagonal step at rate
    ``min(|z0|, |z1|)``), the other coordinates as for ``"axis"``. Both reproduce the drift
    exactly and have non-negative rates; the diagonal stencil moves a mass heading at a
    multiple of 45 degrees straight along its heading, without the sideways spread of the
    donor cell (which puts mass on the slopes beside a valley and so over-predicts
    ``int b dt``).

    Off-diagonal entries are ``>= 0``; column ``l`` sums to ``-(outflow rate through the
    domain's faces)`` (0 in the interior), so ``-column sums`` is the face outflow.
    """
    velocity = np.asarray(velocity, dtype=float)
    p, n = basis.size, basis.dim
    if velocity.shape != (p, n):
        raise InputError(f"velocity has shape {velocity.shape}; expected ({p}, {n})")
    if stencil not in STENCILS:
        raise InputError(f"stencil={stencil!r}; expected one of {STENCILS}")
    if stencil == "diagonal" and (n < 2 or 0 in basis.periodic or 1 in basis.periodic):
        raise InputError(
            "stencil='diagonal' needs coordinates 0 and 1 to be the (non-periodic) position "
            "plane; expected stencil='axis' for this basis"
        )
    z = velocity / basis.spacing  # grid steps per second
    moves = []  # (offset (P, n) of ints, rate (P,))
    per_axis = range(n) if stencil == "axis" else range(2, n)
    for i in per_axis:
        off = np.zeros((p, n), dtype=int)
        off[:, i] = np.sign(z[:, i]).astype(int)
        moves.append((off, np.abs(z[:, i])))
    if stencil == "diagonal":
        a0, a1 = np.abs(z[:, 0]), np.abs(z[:, 1])
        s0, s1 = np.sign(z[:, 0]).astype(int), np.sign(z[:, 1]).astype(int)
        diag = np.zeros((p, n), dtype=int)
        diag[:, 0], diag[:, 1] = s0, s1
        straight = np.zeros((p, n), dtype=int)
        major0 = a0 >= a1
        straight[major0, 0] = s0[major0]
        straight[~major0, 1] = s1[~major0]
        moves += [(diag, np.minimum(a0, a1)), (straight, np.abs(a0 - a1))]
    return stencil_generator(basis, moves)


def stencil_generator(basis: GaussianRBFGrid, moves) -> sp.csr_matrix:
    """Generator ``(P, P)`` of a chain that moves mass between neighbouring centres.

    Parameters
    ----------
    basis : GaussianRBFGrid
        The grid of the ``P`` centres (shape, periodic axes).
    moves : iterable of (ndarray (P, n) of int, ndarray (P,))
        ``(offset, rate)`` pairs: mass at centre ``k`` moves to the centre ``offset[k]``
        grid steps away at rate ``rate[k] >= 0`` (0: no move).

    Returns
    -------
    csr_matrix (P, P)
        Entry ``(target, k)`` the rate of every move from ``k`` to ``target`` (moves to the
        same centre add up); diagonal ``-(sum of k's rates)``. Periodic axes wrap; a move
        past a non-periodic face leaves the chain (its rate is on the diagonal only), so
        column ``k`` sums to minus its face outflow.
    """
    p, n = basis.size, basis.dim
    index = np.array(np.unravel_index(np.arange(p), basis.shape)).T  # (P, n) grid index
    rows, cols, vals = [], [], []
    diagonal = np.zeros(p)
    for off, rate in moves:
        moving = rate > 0
        diagonal[moving] -= rate[moving]  # every move leaves the centre, also across a face
        target = index + off
        inside = moving.copy()
        for i in range(n):
            if i in basis.periodic:
                target[:, i] %= basis.shape[i]
            else:
                inside &= (target[:, i] >= 0) & (target[:, i] < basis.shape[i])
        rows.append(np.ravel_multi_index(target[inside].T, basis.shape))
        cols.append(np.flatnonzero(inside))
        vals.append(rate[inside])
    rows.append(np.arange(p))
    cols.append(np.arange(p))
    vals.append(diagonal)
    gen = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(p, p)
    )
    gen.sum_duplicates()
    return gen


def face_outflow(generator: sp.spmatrix) -> np.ndarray:
    """Rate at which each column's mass leaves the domain, shape ``(P,)`` (>= 0).

    ``-(column sum)``, with sums below 1e-12 of the column's total rate (round-off of a
    conserving column) set to 0.
    """
    loss = -np.asarray(generator.sum(axis=0)).ravel()
    scale = np.abs(generator.diagonal())
    return np.where(loss > 1e-12 * scale, loss, 0.0)


@dataclass(frozen=True)
class MarkovGenerators:
    """Upwind generators of a control-affine system on a basis of ``P`` centres.

    Attributes
    ----------
    velocities : ndarray (m+1, P, n)
        Data-driven velocity at the centres for ``u = 0`` and ``u = e_j``.
    drift : csr_matrix (P, P)
        Generator of ``f`` (``u = 0``).
    forward, backward : tuple of csr_matrix (P, P), length m
        Generators of ``+g_j`` and ``-g_j``.
    dt : float
    diagnostics : dict
        ``max_speed`` (largest |velocity|), ``min_offdiagonal`` (0: Metzler),
        ``max_column_sum`` (0: conserving), ``outflow_columns`` (centres whose moves can
        cross a face), ``seconds``.
    """

    velocities: np.ndarray
    drift: sp.csr_matrix
    forward: tuple
    backward: tuple
    dt: float
    method: str = METHOD
    diagnostics: dict = field(default_factory=dict)
    #: v and w are the expected times / fluxes of the centres' cells (pfnav.program.discretisation)
    discretisation: str = "cells"

    @property
    def n_basis(self) -> int:
        return self.velocities.shape[1]

    @property
    def n_controls(self) -> int:
        return len(self.forward)

    def mass_weights(self) -> np.ndarray:
        """Cell masses: the chain conserves their sum up to the face outflow."""
        return np.ones(self.n_basis)

    def flow_terms(self, forward_only: tuple[int, ...] = ()) -> FlowTerms:
        """Non-negative fluxes along ``+g_j`` and ``-g_j`` (none along ``-g_j`` for the
        controls in ``forward_only``); mass sent across a face or into a blocked centre is
        counted by the program, not kept."""
        blocks = []
        for j in range(self.n_controls):
            blocks.append(FluxBlock(j, +1, self.forward[j], face_outflow(self.forward[j])))
            if j not in forward_only:
                blocks.append(FluxBlock(j, -1, self.backward[j], face_outflow(self.backward[j])))
        return FlowTerms(self.drift, face_outflow(self.drift), tuple(blocks), self.velocities, True)

    def save(self, path) -> None:
        mats = {"drift": self.drift}
        mats.update({f"forward{j}": g for j, g in enumerate(self.forward)})
        mats.update({f"backward{j}": g for j, g in enumerate(self.backward)})
        save_model_npz(
            path,
            {"velocities": self.velocities, "dt": self.dt, "method": self.method},
            mats,
            self.diagnostics,
        )

    @classmethod
    def load(cls, path) -> MarkovGenerators:
        with np.load(path) as f:
            if "velocities" not in f.files:
                raise InputError(
                    f"{path} holds no upwind generators (no 'velocities'); expected the "
                    "output of the operators stage with operators.method = 'upwind'"
                )
            vel = f["velocities"]
            p = vel.shape[1]

            def mat(key):
                return load_sparse(f, key, (p, p))

            m = vel.shape[0] - 1
            diag = load_diagnostics(f)
            return cls(
                vel,
                mat("drift"),
                tuple(mat(f"forward{j}") for j in range(m)),
                tuple(mat(f"backward{j}") for j in range(m)),
                float(f["dt"]),
                str(f["method"]),
                diag,
            )


def upwind_chain(
    basis: GaussianRBFGrid,
    velocities: np.ndarray,
    stencil: str,
    dt: float,
    t0: float,
    *,
    added_drift: sp.spmatrix | None = None,
    unknown: np.ndarray | None = None,
    notes: dict | None = None,
) -> MarkovGenerators:
    """The upwind chain of velocities at the centres: one for designed data
    (:class:`UpwindMarkovEstimator`) and for logged drives
    (:func:`pfnav.learning.logged_chain.upwind_from_transitions`).

    Parameters
    ----------
    basis : GaussianRBFGrid
        ``P`` centres, the chain's states.
    velocities : ndarray, shape (m + 1, P, n)
        ``V_j`` at the centres, flow 0 the drift (``u = 0``), flow ``j`` ``u = e_j``;
        control-affine, so ``g_j = V_j - V_0``.
    stencil : {"diagonal", "axis"}
        Moves of the chain (:func:`upwind_generator`).
    dt : float
        The data's time step, kept with the model.
    t0 : float
        ``time.perf_counter()`` when the fit began (``diagnostics["seconds"]`` counts from it).
    added_drift : sparse (P, P), optional
        Added to the drift generator before ``unknown`` is applied (a diffusion generator).
    unknown : ndarray of bool, shape (P,), optional
        Centres without data: their moves out of and into them removed (:func:`keep_out`).
    notes : dict, optional
        Diagnostics written before the chain's own (``max_speed`` ... ``outflow_columns``).

    Returns
    -------
    MarkovGenerators
        ``diagnostics`` also holds ``uncovered_centres`` with ``unknown`` and ``seconds``.
    """
    if stencil not in STENCILS:
        raise InputError(f"stencil={stencil!r}; expected one of {STENCILS}")
    drift_vel = velocities[0]
    inputs = velocities[1:] - drift_vel[None]  # control-affine: g_j = V(e_j) - V(0)
    drift = upwind_generator(basis, drift_vel, stencil)
    if added_drift is not None:
        drift = (drift + added_drift).tocsr()
    forward = tuple(upwind_generator(basis, g, stencil) for g in inputs)
    backward = tuple(upwind_generator(basis, -g, stencil) for g in inputs)
    if unknown is not None:
        drift = keep_out(drift, unknown)
        forward = tuple(keep_out(g, unknown) for g in forward)
        backward = tuple(keep_out(g, unknown) for g in backward)
    gens = (drift, *forward, *backward)
    offdiag = [g - sp.diags(g.diagonal()) for g in gens]
    diagnostics = dict(notes or {})
    diagnostics.update(
        {
            "max_speed": float(np.linalg.norm(velocities, axis=2).max()),
            "min_offdiagonal": float(min(o.min() for o in offdiag)),
            "max_column_sum": float(max(np.asarray(g.sum(axis=0)).max() for g in gens)),
            "outflow_columns": int(sum(np.count_nonzero(face_outflow(g)) for g in gens)),
        }
    )
    if unknown is not None:
        diagnostics["uncovered_centres"] = int(np.count_nonzero(unknown))
    diagnostics["seconds"] = time.perf_counter() - t0
    return MarkovGenerators(velocities, drift, forward, backward, dt, METHOD, diagnostics)


def keep_out(generator: sp.spmatrix, unknown: np.ndarray) -> sp.csr_matrix:
    """``generator`` with the moves out of and into the ``unknown`` centres removed.

    Columns of unknown centres become 0 (no moves); off-diagonal entries in their rows
    become 0, so a covered centre's move into an unknown one now only leaves the chain:
    its column sums to minus that rate (:func:`face_outflow` counts it).
    """
    gen = generator.tocoo()
    unknown = np.asarray(unknown, dtype=bool)
    drop = unknown[gen.col] | (unknown[gen.row] & (gen.row != gen.col))
    out = sp.csr_matrix((gen.data[~drop], (gen.row[~drop], gen.col[~drop])), shape=generator.shape)
    out.eliminate_zeros()
    return out


class UpwindMarkovEstimator:
    """Learn upwind Markov generators from snapshot data (estimator; model: MarkovGenerators).

    Parameters
    ----------
    basis : GaussianRBFGrid
        Its centres are the chain's states; its functions weight the velocity estimate.
    bandwidth : float
        Width of the velocity estimate's kernel in units of sigma (:func:`centre_velocities`).
    stencil : {"diagonal", "axis"}
        Moves of the chain (:func:`upwind_generator`).
    """

    def __init__(self, basis: GaussianRBFGrid, bandwidth: float = 0.5, stencil: str = "diagonal"):
        self.basis = basis
        self.bandwidth = bandwidth
        self.stencil = stencil

    def fit(self, data: SnapshotData) -> UpwindMarkovEstimator:
        t0 = time.perf_counter()
        vel = centre_velocities(self.basis, data, float(self.bandwidth))
        self.model_ = upwind_chain(self.basis, vel, self.stencil, float(data.dt), t0)
        self.timings_ = {"total": self.model_.diagnostics["seconds"]}
        return self

    def fetch_model(self) -> MarkovGenerators:
        return self.model_


def _make_chain(basis, options) -> UpwindMarkovEstimator:
    return UpwindMarkovEstimator(
        basis, float(options.get("bandwidth", 0.5)), options.get("stencil", "diagonal")
    )


CHAIN_BACKENDS = (Backend(METHOD, _make_chain, MarkovGenerators.load, ("bandwidth", "stencil")),)
