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

The program (:func:`build_markov_problem`, :func:`solve_markov`) is the one of
:mod:`pfnav.program` written on this chain: ``v`` are the centre masses (occupation
times), the source ``m`` is h0 sampled at the centres (non-negative, see
:func:`nodal_source`), and where mass can leave ``X`` or enter an obstacle it is counted:

    min   q_weight * q v + sum_k c_k (sum_j R_j (w_jk+ + w_jk-)^2) / v_k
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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import SnapshotData
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.io import load_diagnostics, load_sparse, save_model_npz
from pfnav.program import GAMMA_SLACK, NavigationProblem, NavigationSolution, build_problem
from pfnav.sets import Disc

METHOD = "upwind"
SUCCESS = ("optimal",)
#: relative slack that absorbs floating-point rounding in the feedback's ratio
_ROUNDING = 1e-9


# -- the chain -------------------------------------------------------------------------------
def centre_velocities(
    basis: GaussianRBFGrid,
    data: SnapshotData,
    bandwidth: float = 1.0,
    chunk_size: int | None = None,
) -> np.ndarray:
    """Kernel-weighted mean velocity of every flow at every centre, shape ``(m+1, P, n)``.

    ``out[j, k] = sum_i K_k(x_i) (y_ji - x_i) / dt / sum_i K_k(x_i)`` with the kernel
    ``K_k = psi_k ** (1 / bandwidth**2)``, a Gaussian of width ``bandwidth * sigma``
    (1: the basis function itself). A window of width s averages the velocity over it and
    so biases it: for the Dubins heading, ``E[cos(th - th_k)] = exp(-s^2 / 2)``, i.e. the
    chain runs 7.5 % slow at s = sigma = 0.39 rad and 2 % slow at s = sigma / 2.
    Differences along periodic coordinates are taken on the circle.

    The sums run over chunks of ``chunk_size`` samples (default
    :meth:`GaussianRBFGrid.default_chunk_size`); the result depends on the chunking only
    through floating-point summation order. Cost linear in the number of samples (and so
    in the number of centres at fixed samples per centre), memory ``O(chunk + P)``.
    """
    if data.x.shape[1] != basis.dim:
        raise InputError(
            f"snapshots have {data.x.shape[1]} coordinates; expected {basis.dim} for this basis"
        )
    if not (np.isfinite(bandwidth) and 0 < bandwidth <= 1):
        raise InputError(f"bandwidth={bandwidth!r}; expected 0 < bandwidth <= 1 (units of sigma)")
    # Sums over the samples, one chunk of samples at a time: memory O(chunk x stencil + P),
    # not the (P, Q) basis matrix (35 M entries, 0.9 GB, at 300^2 centres x 30 samples each).
    weight = np.zeros(basis.size)
    total = np.zeros((data.y.shape[0], basis.size, basis.dim))
    for lo, psi in basis.evaluate_chunks(data.x, chunk_size):
        if bandwidth != 1.0:
            psi.data **= 1.0 / bandwidth**2
        psi_t = psi.T  # (P, chunk), CSC: no conversion needed for the products
        weight += np.asarray(psi.sum(axis=0)).ravel()
        x = data.x[lo : lo + psi.shape[0]]
        for j, y in enumerate(data.y):
            step = y[lo : lo + psi.shape[0]] - x
            for i in basis.periodic:
                period = basis.domain.widths[i]
                step[:, i] = (step[:, i] + period / 2) % period - period / 2
            total[j] += psi_t @ (step / data.dt)
    empty = np.flatnonzero(weight <= 0)
    if empty.size:
        raise InputError(
            f"{empty.size} basis functions (first centre {basis.centres[empty[0]].tolist()}) "
            "see no snapshot; expected samples covering the whole domain"
        )
    return total / weight[None, :, None]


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
    index = np.array(np.unravel_index(np.arange(p), basis.shape)).T  # (P, n) grid index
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

    @property
    def n_basis(self) -> int:
        return self.velocities.shape[1]

    @property
    def n_controls(self) -> int:
        return len(self.forward)

    @property
    def generators(self) -> tuple:
        """``(M0, M1+, ..., Mm+)``: the forward chain (the shape :mod:`pfnav.program` reads)."""
        return (self.drift, *self.forward)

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

    def __init__(self, basis: GaussianRBFGrid, bandwidth: float = 1.0, stencil: str = "diagonal"):
        self.basis = basis
        self.bandwidth = bandwidth
        self.stencil = stencil

    def fit(self, data: SnapshotData) -> UpwindMarkovEstimator:
        t0 = time.perf_counter()
        vel = centre_velocities(self.basis, data, float(self.bandwidth))
        drift_vel = vel[0]
        inputs = vel[1:] - drift_vel[None]  # control-affine: g_j = V(e_j) - V(0)
        if self.stencil not in STENCILS:
            raise InputError(f"stencil={self.stencil!r}; expected one of {STENCILS}")
        drift = upwind_generator(self.basis, drift_vel, self.stencil)
        forward = tuple(upwind_generator(self.basis, g, self.stencil) for g in inputs)
        backward = tuple(upwind_generator(self.basis, -g, self.stencil) for g in inputs)
        gens = (drift, *forward, *backward)
        offdiag = [g - sp.diags(g.diagonal()) for g in gens]
        diagnostics = {
            "max_speed": float(np.linalg.norm(vel, axis=2).max()),
            "min_offdiagonal": float(min(o.min() for o in offdiag)),
            "max_column_sum": float(max(np.asarray(g.sum(axis=0)).max() for g in gens)),
            "outflow_columns": int(sum(np.count_nonzero(face_outflow(g)) for g in gens)),
        }
        self.timings_ = {"total": time.perf_counter() - t0}
        diagnostics["seconds"] = self.timings_["total"]
        self.model_ = MarkovGenerators(
            vel, drift, forward, backward, float(data.dt), METHOD, diagnostics
        )
        return self

    def fetch_model(self) -> MarkovGenerators:
        return self.model_


# -- the program -----------------------------------------------------------------------------
def nodal_source(
    basis: GaussianRBFGrid, initial: Callable, free: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Initial centre masses: ``m_k = h0(c_k) / sum_l psi_l(c_k)``, scaled to ``c . m = 1``.

    Non-negative and zero off X0 (unlike the L2 projection, whose ringing puts positive
    and negative sources next to obstacles and faces, which a chain that cannot move
    mass "through" centres cannot absorb). ``sum_l psi_l(c_k) m_k`` reproduces h0 at the
    centres; ``c . m = int Psi^T m = 1`` makes ``v`` the density of unit mass.
    """
    centres = basis.centres[free]
    h = np.asarray(initial(centres), dtype=float)
    if not np.any(h > 0):
        raise InputError(
            "no basis centre outside the sink lies in the initial set; expected a finer basis "
            "(spacing below the radius of X0) or a larger X0"
        )
    partition = np.asarray(basis.evaluate(centres).sum(axis=1)).ravel()
    m = h / partition
    return m / float(c @ m)


@dataclass(frozen=True)
class MarkovProblem:
    """The program of the module docstring; vectors over the ``n_active`` active centres.

    Attributes
    ----------
    base : NavigationProblem
        Index sets, quadrature moments (``d1, d2, q_moment, c``), bounds and weights.
    m : ndarray (n_active,)                source (centre masses of h0)
    flux_blocks : tuple of (j, sign, csr (n_active, n_active))
        Generator of control ``j`` in direction ``sign`` restricted to the active centres;
        a curvature run has no backward block for ``u1``.
    drift_block : csr (n_active, n_active)
    collision_rows, outflow : dict (j, sign) or "drift" -> ndarray (n_active,)
        Inflow into obstacle centres and outflow through the faces per unit flux.
    collision_budget, leak_budget : float   fractions of the initial mass
    loss_penalty : float                    objective charge per unit of lost mass
    no_approach : tuple of (index (n_c,), coefficients dict)
        Rows ``sum_b a_b[k] x_b[index[k]] <= 0`` (``b`` = "drift" with ``x = v``, or a flux
        block ``(j, sign)``): at centres next to a face or an obstacle the velocity of
        the centre's flux has no component towards it (see :func:`build_markov_problem`).
    """

    base: NavigationProblem
    m: np.ndarray
    flux_blocks: tuple
    drift_block: sp.csr_matrix
    collision_rows: dict
    outflow: dict
    collision_budget: float
    leak_budget: float
    loss_penalty: float = 0.0
    no_approach: tuple = ()
    timings: dict = field(default_factory=dict)


def build_markov_problem(
    basis: GaussianRBFGrid,
    model: MarkovGenerators,
    *,
    initial: Callable[[np.ndarray], np.ndarray],
    target: Disc,
    obstacles: Sequence[Disc] = (),
    traversability: Callable[[np.ndarray], np.ndarray],
    gamma: float | None,
    control_bound=None,
    control_weight=None,
    q_weight: float = 1.0,
    obstacle_margin: float = 0.0,
    sink_margin: float = 0.0,
    quadrature_per_spacing: int = 3,
    curvature: float | None = None,
    collision_budget: float = 0.0,
    leak_budget: float = 0.0,
    loss_penalty: float = 0.0,
    boundary_layers: int = 0,
    obstacle_layers: int = 0,
) -> MarkovProblem:
    """Assemble the upwind program (arguments as :func:`pfnav.program.build_problem`).

    ``collision_budget`` / ``leak_budget``: the largest fraction of the initial mass the
    chain may send into the (inflated) obstacles / out through the domain's faces;
    ``loss_penalty`` charges lost mass in the objective.

    ``boundary_layers`` / ``obstacle_layers``: no-approach rows (as
    :func:`pfnav.program.build_problem`'s no-outflow rows) on the active centres of the
    outermost ``boundary_layers`` grid layers at each face (normal: the face's outward
    normal) and on those within ``obstacle_layers`` spacings of an inflated obstacle
    (normal: from the centre towards the obstacle's centre): ``nu . V(c_k) u_k <= 0`` for
    the centre's velocity ``V`` and gain ``u_k``. The chain itself only counts mass that
    crosses; these rows keep the *feedback* near a face or an obstacle from pointing at it
    (by the convex-combination argument, exactly where only such centres carry mass and
    the car's heading is a centre's). With forward motion only (curvature) a centre
    heading at a face cannot meet them, so leave them at 0 there.
    """
    t0 = time.perf_counter()
    for name, val in (("collision_budget", collision_budget), ("leak_budget", leak_budget)):
        if not (np.isfinite(val) and 0 <= val < 1):
            raise InputError(f"{name}={val!r}; expected a fraction 0 <= value < 1")
    if not (np.isfinite(loss_penalty) and loss_penalty >= 0):
        raise InputError(f"loss_penalty={loss_penalty!r}; expected a number >= 0")
    for name, val in (("boundary_layers", boundary_layers), ("obstacle_layers", obstacle_layers)):
        if int(val) != val or val < 0:
            raise InputError(f"{name}={val!r}; expected a non-negative integer")
    if control_bound is None:
        raise InputError(
            "control_bound=None; the upwind program needs bounds L_j (its rates scale with "
            "them and the ratio feedback is bounded by them)"
        )
    base = build_problem(
        basis,
        model,
        initial=initial,
        target=target,
        obstacles=obstacles,
        traversability=traversability,
        gamma=gamma,
        control_bound=control_bound,
        control_weight=control_weight,
        q_weight=q_weight,
        obstacle_margin=obstacle_margin,
        sink_margin=sink_margin,
        quadrature_per_spacing=quadrature_per_spacing,
        curvature=curvature,
        dynamics=None,  # the chain accounts for the faces itself (outflow, leak_budget)
    )
    if curvature is not None and model.n_controls != 2:
        raise InputError(
            f"curvature needs a car with 2 controls (speed, turn rate); got {model.n_controls}"
        )
    free, act = base.free, base.active_mask
    act_idx = free[act]
    blocked_idx = free[~act]

    def restrict(gen):
        return gen[act_idx][:, act_idx].tocsr()

    def collision(gen):
        if blocked_idx.size == 0:
            return np.zeros(act_idx.size)
        return np.asarray(gen[blocked_idx][:, act_idx].sum(axis=0)).ravel()

    blocks, coll, out = [], {}, {}
    for j in range(model.n_controls):
        for sign, gen in ((1, model.forward[j]), (-1, model.backward[j])):
            if curvature is not None and j == 0 and sign < 0:
                continue  # forward motion only
            blocks.append((j, sign, restrict(gen)))
            coll[(j, sign)] = collision(gen)
            out[(j, sign)] = face_outflow(gen)[act_idx]
    coll["drift"] = collision(model.drift)
    out["drift"] = face_outflow(model.drift)[act_idx]
    m_all = nodal_source(basis, initial, free, base.c)
    rows = _no_approach_rows(
        basis, model, act_idx, blocks, obstacles, obstacle_margin, boundary_layers, obstacle_layers
    )
    return MarkovProblem(
        base=base,
        m=m_all[act],
        flux_blocks=tuple(blocks),
        drift_block=restrict(model.drift),
        collision_rows=coll,
        outflow=out,
        collision_budget=float(collision_budget),
        leak_budget=float(leak_budget),
        loss_penalty=float(loss_penalty),
        no_approach=rows,
        timings={**base.timings, "assemble": time.perf_counter() - t0},
    )


def _no_approach_rows(
    basis, model, act_idx, blocks, obstacles, obstacle_margin, boundary_layers, obstacle_layers
) -> tuple:
    """Index sets and coefficients of the no-approach rows (see build_markov_problem)."""
    centres = basis.centres[act_idx]
    pos_dims = [i for i in range(basis.dim) if i not in basis.periodic][:2]
    sets = []  # (index into active centres, unit normals (n_c, n))
    dom = basis.domain
    tol = (boundary_layers - 1 + 1e-9) * basis.spacing
    for i in pos_dims if boundary_layers > 0 else ():
        for bound, sign in ((dom.lower[i], -1.0), (dom.upper[i], 1.0)):
            k = np.flatnonzero(np.abs(centres[:, i] - bound) <= tol[i])
            normal = np.zeros((k.size, basis.dim))
            normal[:, i] = sign
            sets.append((k, normal))
    reach = obstacle_layers * float(np.max(basis.spacing[pos_dims]))
    for obs in obstacles if obstacle_layers > 0 else ():
        near = obs.contains(centres, margin=obstacle_margin + reach + 1e-9)
        k = np.flatnonzero(near)
        toward = np.zeros((k.size, basis.dim))
        diff = obs.centre - centres[k][:, list(obs.dims)]
        toward[:, list(obs.dims)] = diff / np.linalg.norm(diff, axis=1, keepdims=True)
        sets.append((k, toward))
    vel = model.velocities[:, act_idx]  # (m+1, n_active, n)
    rows = []
    for k, normal in sets:
        if k.size == 0:
            continue
        coef = {"drift": np.einsum("kn,kn->k", normal, vel[0, k])}
        for j, s, _ in blocks:
            coef[(j, s)] = s * np.einsum("kn,kn->k", normal, vel[j + 1, k] - vel[0, k])
        rows.append((k, coef))
    return tuple(rows)


@dataclass(frozen=True)
class MarkovSolution(NavigationSolution):
    """:class:`pfnav.program.NavigationSolution` plus the chain's predicted losses.

    collision_mass, leak_mass : float
        Predicted fraction of the initial mass entering the obstacles / leaving ``X``.
    """

    collision_mass: float = float("nan")
    leak_mass: float = float("nan")


def solve_markov(
    problem: MarkovProblem,
    solver: str = "CLARABEL",
    verbose: bool = False,
    solver_options: dict | None = None,
):
    """Solve the upwind program; returns a :class:`MarkovSolution`.

    ``solver_options`` go to the solver (e.g. Clarabel's ``tol_feas``: on coarse chains the
    primal residual can stall just above Clarabel's default 1e-8, which cvxpy reports as
    ``optimal_inaccurate``; the residual reached is recorded as ``liouville_residual``).
    """
    base = problem.base
    act = base.active_mask
    na, mctrl = int(act.sum()), base.n_controls
    v = cp.Variable(na, name="v")
    t = cp.Variable(na, name="t")
    fluxes = [
        cp.Variable(na, name=f"w{j}{'+' if s > 0 else '-'}") for j, s, _ in problem.flux_blocks
    ]
    flow = problem.drift_block @ v
    collision = problem.collision_rows["drift"] @ v
    leak = problem.outflow["drift"] @ v
    speed = [0] * mctrl  # w_j+ + w_j- (the magnitude the bounds and the cost see)
    for (j, s, block), w in zip(problem.flux_blocks, fluxes, strict=True):
        flow = flow + block @ w
        collision = collision + problem.collision_rows[(j, s)] @ w
        leak = leak + problem.outflow[(j, s)] @ w
        speed[j] = speed[j] + w
    mass = float(problem.m.sum())
    cons = [v >= 0, -flow == problem.m]
    cons += [w >= 0 for w in fluxes]
    cons += [speed[j] <= base.control_bound[j] * v for j in range(mctrl)]
    block_vars = dict(zip([(j, s) for j, s, _ in problem.flux_blocks], fluxes, strict=True))
    for index, coef in problem.no_approach:
        normal = cp.multiply(coef["drift"], v[index])
        for key, a in coef.items():
            if key != "drift":
                normal = normal + cp.multiply(a, block_vars[key][index])
        cons.append(normal <= 0)
    cons += [collision <= problem.collision_budget * mass, leak <= problem.leak_budget * mass]
    if base.curvature is not None:
        cons.append(base.curvature * speed[1] <= speed[0])
    # lost mass (collided or left X) stops costing anything, so without a charge losing
    # it is a cheap way to lower the cost and the budgets fill up: charge loss_penalty
    # (objective units per unit of initial mass; a car's whole trip costs ~65 here)
    lost = problem.loss_penalty * (collision + leak) / mass
    if base.gamma is not None:
        cons.append(base.d2[act] @ v <= base.gamma * (1 - GAMMA_SLACK))
    scaled = cp.vstack([2.0 * np.sqrt(base.control_weight[j]) * speed[j] for j in range(mctrl)])
    cons.append(cp.SOC(t + v, cp.vstack([scaled, cp.reshape(t - v, (1, na), order="C")]), axis=0))
    objective = base.q_weight * (base.q_moment[act] @ v) + base.c[act] @ t + lost
    prob = cp.Problem(cp.Minimize(objective), cons)
    t0 = time.perf_counter()
    try:
        prob.solve(solver=solver, verbose=verbose, **(solver_options or {}))
    except cp.error.SolverError:
        pass  # reported through the status below
    total = time.perf_counter() - t0
    status = prob.status or "solver_error"
    stats = prob.solver_stats
    solve_seconds = stats.solve_time if (stats is not None and stats.solve_time) else total
    return _markov_solution(
        problem, prob, status, v, fluxes, solver, {"solve": solve_seconds, "cvxpy_total": total}
    )


def _markov_solution(problem, prob, status, v, fluxes, solver, timings) -> MarkovSolution:
    base = problem.base
    act = base.active_mask
    idx = base.free[act]
    p, mctrl = base.n_basis, base.n_controls
    v_full, w_full = np.zeros(p), np.zeros((mctrl, p))
    resid = coll = leak = float("nan")
    ok = status in SUCCESS and v.value is not None
    if v.value is not None:
        vv = np.maximum(v.value, 0.0)
        flux_vals = [np.maximum(w.value, 0.0) for w in fluxes]
        v_full[idx] = vv
        for (j, s, _), w in zip(problem.flux_blocks, flux_vals, strict=True):
            w_full[j, idx] += s * w
        w_full = _clip_pointwise(base, v_full, w_full)
        flow = problem.drift_block @ vv
        coll_val = problem.collision_rows["drift"] @ vv
        leak_val = problem.outflow["drift"] @ vv
        for (j, s, block), w in zip(problem.flux_blocks, flux_vals, strict=True):
            flow = flow + block @ w
            coll_val += problem.collision_rows[(j, s)] @ w
            leak_val += problem.outflow[(j, s)] @ w
        resid = float(np.abs(-flow - problem.m).max())
        mass = float(problem.m.sum())
        coll, leak = float(coll_val / mass), float(leak_val / mass)
    vf = v_full[base.free]
    return MarkovSolution(
        v=v_full,
        w=w_full,
        status=status,
        success=bool(ok),
        solver=solver,
        objective=float(prob.value) if prob.value is not None else float("nan"),
        traversability=float(base.d2 @ vf),
        obstacle_mass=float(base.d1 @ vf),
        expected_time=float(base.c @ vf),
        liouville_residual=resid,
        timings={**problem.timings, **timings},
        collision_mass=coll,
        leak_mass=leak,
    )


def _clip_pointwise(base: NavigationProblem, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Clip ``w`` onto ``|w_j| <= L_j v`` and the curvature cone exactly (solver tolerance
    would otherwise let the ratio feedback exceed its bounds by ~1e-8)."""
    w = w.copy()
    if base.curvature is not None:
        w[0] = np.maximum(w[0], 0.0)
        lim = (1 - _ROUNDING) * w[0] / base.curvature
        w[1] = np.clip(w[1], -lim, lim)
    lim = (1 - _ROUNDING) * base.control_bound[:, None] * v[None, :]
    return np.clip(w, -lim, lim)


def solve_markov_checked(
    problem: MarkovProblem,
    solver: str = "CLARABEL",
    verbose: bool = False,
    solver_options: dict | None = None,
):
    """:func:`solve_markov`, raising :class:`InfeasibleProblemError` on failure."""
    sol = solve_markov(problem, solver=solver, verbose=verbose, solver_options=solver_options)
    if not sol.success:
        raise InfeasibleProblemError(
            f"the upwind navigation program was not solved: solver {solver} returned "
            f"'{sol.status}' (gamma={problem.base.gamma}, collision_budget="
            f"{problem.collision_budget:g}, leak_budget={problem.leak_budget:g}); expected a "
            "larger gamma or budget, looser bounds, or a smaller curvature C",
            sol.status,
        )
    return sol


# -- pipeline stages (called by pfnav.pipeline when operators.method is "upwind") -------------
#: program keys of the A-NSDMD program that have no meaning on the chain
_NOT_APPLICABLE = ("initial_fit", "unit_cost_weights")


def markov_problem_for(cfg: dict, sc, model: MarkovGenerators, gamma="config") -> MarkovProblem:
    """The upwind program of an experiment's config (``program`` keys as for A-NSDMD, plus
    ``collision_budget`` and ``leak_budget``)."""
    p = cfg["program"]
    for key in _NOT_APPLICABLE:
        if p.get(key) not in (None, False, 0):
            raise InputError(
                f"program.{key}={p[key]!r} has no effect with operators.method='upwind' (the "
                "chain budgets face outflow itself and uses centre masses); expected it unset"
            )
    from pfnav.pipeline import program_kwargs

    return build_markov_problem(
        sc.basis,
        model,
        **program_kwargs(cfg, sc, gamma),
        collision_budget=float(p.get("collision_budget", 0.0)),
        leak_budget=float(p.get("leak_budget", 0.0)),
        loss_penalty=float(p.get("loss_penalty", 0.0)),
        boundary_layers=int(p.get("boundary_layers", 0)),
        obstacle_layers=int(p.get("obstacle_layers", 0)),
    )


def stage_upwind_operators(cfg: dict, snapshots, out, name: str = "experiment") -> MarkovGenerators:
    from pfnav.dynamics import make_dynamics
    from pfnav.pipeline import load_snapshots, log
    from pfnav.scenario import basis_from_config, domain_from_config

    basis = basis_from_config(cfg, domain_from_config(cfg, make_dynamics(cfg["dynamics"])))
    ocfg = cfg.get("operators", {})
    est = UpwindMarkovEstimator(
        basis, float(ocfg.get("bandwidth", 1.0)), ocfg.get("stencil", "diagonal")
    )
    model = est.fit(load_snapshots(snapshots)).fetch_model()
    model.save(out)
    d = model.diagnostics
    log(
        name,
        f"operators: upwind Markov chain, {model.n_basis} centres, max speed "
        f"{d['max_speed']:.3g}, min off-diagonal {d['min_offdiagonal']:.3g} ({d['seconds']:.2f} s)",
    )
    return model


def _record(sol: MarkovSolution) -> dict:
    """The Galerkin solution's record plus the chain's lost-mass figures."""
    from pfnav.pipeline import _solution_record

    return {
        **_solution_record(sol),
        "collision_mass": sol.collision_mass,
        "leak_mass": sol.leak_mass,
    }


def stage_upwind_solution(
    cfg: dict, operators, out_npz, out_json, name: str = "experiment"
) -> dict:
    """As :func:`pfnav.pipeline.stage_solution`, on the upwind chain."""
    from pfnav.io import save_npz_atomic, write_json_atomic
    from pfnav.pipeline import log
    from pfnav.scenario import Scenario

    sc = Scenario.from_config(cfg, name)
    model = MarkovGenerators.load(operators)
    solver = cfg["program"].get("solver", "CLARABEL")
    options = dict(cfg["program"].get("solver_options") or {})
    t0 = time.perf_counter()
    sol = solve_markov_checked(markov_problem_for(cfg, sc, model), solver, solver_options=options)
    arrays = {"v": sol.v, "w": sol.w}
    record = {"solution": _record(sol)}
    if cfg["program"].get("compare_unconstrained", False):
        free = solve_markov_checked(
            markov_problem_for(cfg, sc, model, gamma=None), solver, solver_options=options
        )
        arrays.update(v_unconstrained=free.v, w_unconstrained=free.w)
        record["unconstrained"] = _record(free)
    record["seconds"] = time.perf_counter() - t0
    save_npz_atomic(out_npz, **arrays)
    write_json_atomic(out_json, record)
    log(
        name,
        f"solution (upwind): {sol.status}, d2 v = {sol.traversability:.4f} (gamma "
        f"{cfg['program'].get('gamma')}), collision {sol.collision_mass:.2g}, leak "
        f"{sol.leak_mass:.2g}, solver {sol.timings['solve']:.2f} s",
    )
    return record
