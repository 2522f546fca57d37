"""What the program's unknowns are, and how the program's vectors are weighted.

Two discretisations, one per kind of backend (a model names its own in
``model.discretisation``):

``coefficients`` (the Galerkin backends, FORMULATION.md section 4)
    ``rho = Psi^T v``. A linear functional ``int_X1 f rho`` is ``(int_X1 f Psi)^T v``, so
    the program's vectors are quadrature moments over ``X1 = X \\ N_eps(XT)``:
    ``W[i, k] = vol * psi_k(node_i)`` on the nodes in ``X1``. The source ``m`` holds the
    coefficients of h0 (its L2 projection, or a non-negative fit).

``cells`` (the upwind chain)
    ``v_k`` is the expected time the vehicle spends in the cell of centre ``k`` (the grid
    cell it stands for), ``w_jk`` the matching flux. Time in the cell is time, whatever part
    of the cell lies in the sink or beyond a face, so ``c_k = 1``, and ``int b rho`` is
    ``sum_k bbar_k v_k`` with ``bbar_k`` the average of ``b`` over the cell:
    ``W[i, k] = 1 / n_k`` for the ``n_k`` quadrature nodes nearest to centre ``k``. The
    source ``m_k`` is the mass of h0 in cell ``k`` (non-negative, unit total).

Weighting the chain by the truncated integrals ``int_X1 psi_k`` instead (as pfnav did
before) made ``c_k`` vary 4x across the active centres and under-counted the time spent
next to the faces and the sink.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import lsq_linear

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid

INITIAL_FITS = ("projection", "nonnegative")


class Discretisation(Protocol):
    name: str

    def weights(self, basis: GaussianRBFGrid, nodes, volume: float, in_x1) -> sp.csc_matrix:
        """``W`` of shape ``(N_q, P)``: ``W^T f(nodes)`` is the program's vector for ``f``."""

    def source(self, basis, nodes, volume: float, h, in_x1, free, fit) -> np.ndarray:
        """The source ``m`` on the ``free`` functions, shape ``(n_free,)``; ``h`` is h0 at
        the nodes, zero off ``X1`` and of unit mass (``sum(h) * volume = 1``)."""


def initial_coefficients(psi, h: np.ndarray, volume: float, fit: str = "nonnegative"):
    """Coefficients ``m`` of h0 in the basis, from quadrature nodes ``psi`` (N_q, n_free).

    ``"projection"``: the L2 projection ``Lambda m = int Psi h0`` (FORMULATION.md 4).
    ``"nonnegative"``: the same least-squares fit with ``m >= 0``. The projection of a
    discontinuous h0 (an indicator of X0) rings: it has negative coefficients next to the
    set, which ask the Liouville equation for a sink there and make the program infeasible
    under one-signed controls (the curvature constraint's forward motion). Where the
    projection is non-negative both fits agree.
    """
    if fit == "projection":
        gram = (volume * (psi.T @ psi)).tocsc()
        return np.asarray(spla.spsolve(gram, volume * (psi.T @ h)))
    if fit == "nonnegative":
        scale = np.sqrt(volume)
        res = lsq_linear(psi * scale, h * scale, bounds=(0.0, np.inf), lsmr_tol="auto", tol=1e-10)
        return res.x
    raise InputError(f"initial_fit={fit!r}; expected one of {INITIAL_FITS}")


@dataclass(frozen=True)
class Coefficients:
    name: str = "coefficients"

    def weights(self, basis, nodes, volume, in_x1):
        psi = basis.evaluate(nodes).tocsc()
        return (sp.diags(volume * in_x1.astype(float)) @ psi).tocsc()

    def source(self, basis, nodes, volume, h, in_x1, free, fit):
        psi = basis.evaluate(nodes[in_x1])[:, free].tocsc()
        return initial_coefficients(psi, h[in_x1], volume, fit or "projection")


def cell_memberships(basis: GaussianRBFGrid, x) -> sp.csr_matrix:
    """Share of each point in the grid cells of the centres, shape ``(N, P)``, rows sum to 1.

    A cell is the box of half a spacing around its centre (clipped to the domain; periodic
    coordinates wrap). A point on the boundary of two cells (a quadrature node of an odd
    number of nodes per spacing lies there) counts half in each, so that every interior cell
    gets a symmetric set of nodes.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    n_pts = x.shape[0]
    choices = []  # per coordinate: (index (N, 2), weight (N, 2))
    for i, n in enumerate(basis.shape):
        frac = (x[:, i] - basis.domain.lower[i]) / basis.spacing[i] + 0.5
        nearest = np.rint(frac)
        tie = np.abs(frac - nearest) < 1e-9  # on a cell boundary, up to round-off
        k = np.where(tie, nearest, np.floor(frac)).astype(np.int64)
        idx = np.stack([k, k - 1], axis=1)
        wgt = np.stack([np.where(tie, 0.5, 1.0), np.where(tie, 0.5, 0.0)], axis=1)
        idx = idx % n if i in basis.periodic else np.clip(idx, 0, n - 1)
        choices.append((idx, wgt))
    rows, cols, vals = [], [], []
    for combo in np.ndindex(*(2,) * basis.dim):
        w = np.ones(n_pts)
        multi = []
        for i, c in enumerate(combo):
            w = w * choices[i][1][:, c]
            multi.append(choices[i][0][:, c])
        keep = w > 0
        rows.append(np.flatnonzero(keep))
        cols.append(np.ravel_multi_index(tuple(m[keep] for m in multi), basis.shape))
        vals.append(w[keep])
    out = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_pts, basis.size),
    )
    out.sum_duplicates()
    return out


@dataclass(frozen=True)
class Cells:
    name: str = "cells"

    def weights(self, basis, nodes, volume, in_x1):
        share = cell_memberships(basis, nodes).tocsc()
        count = np.asarray(share.sum(axis=0)).ravel()
        if np.any(count == 0):
            raise InputError(
                f"{int(np.sum(count == 0))} cells of the basis hold no quadrature node; "
                "expected quadrature_per_spacing >= 1 nodes per spacing"
            )
        return (share @ sp.diags(1.0 / count)).tocsc()

    def source(self, basis, nodes, volume, h, in_x1, free, fit):
        if fit is not None:
            raise InputError(
                f"initial_fit={fit!r} has no meaning for cell masses (the chain's source is the "
                "mass of h0 in each cell); expected it unset"
            )
        mass = cell_memberships(basis, nodes).T @ (h * volume)
        m = mass[free]
        if not np.any(m > 0):
            raise InputError(
                "the initial density has no mass in the cells of the free centres; expected X0 "
                "outside the target"
            )
        return m / m.sum()


DISCRETISATIONS = {d.name: d for d in (Coefficients(), Cells())}


def discretisation(name: str) -> Discretisation:
    if name not in DISCRETISATIONS:
        raise InputError(f"discretisation {name!r}; expected one of {sorted(DISCRETISATIONS)}")
    return DISCRETISATIONS[name]
