"""The interface between operator backends and the convex program.

Every way of learning the dynamics of densities (:mod:`pfnav.learning.backends` lists them) fits a
model that gives the program builder (:func:`pfnav.program.problem.build_problem`) the same
things, so that there is one program, one solve and one set of guarantees for all:

- :meth:`OperatorModel.flow_terms`: the drift generator and one generator per flux
  variable (:class:`FluxBlock`), with the rate at which each sends mass out through the
  domain's faces;
- ``velocities``: the velocity of every flow at every centre, learned from the data (the
  program's no-approach rows use them, never the true model);
- ``discretisation``: what the unknowns ``v``, ``w`` are (coefficients of a Galerkin
  expansion, or masses of the cells of a chain; :mod:`pfnav.program.discretisation`);
- :meth:`OperatorModel.mass_weights`: the linear functional ``mu`` the model's dynamics
  conserve up to the accounted outflow (``mu^T M = -outflow``); the contract tests check it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp

from pfnav.learning.basis import GaussianRBFGrid

#: sign of a flux variable: +1 / -1 a non-negative flux along +g_j / -g_j; 0 a signed one
SIGNED = 0


@dataclass(frozen=True)
class FluxBlock:
    """One flux variable of the program and the generator it drives.

    Attributes
    ----------
    control : int
        Index ``j`` of the control this flux belongs to.
    sign : {+1, -1, 0}
        ``+1`` / ``-1``: a non-negative variable ``w >= 0`` moving mass along ``+g_j`` /
        ``-g_j`` (the chain, whose upwind rates differ by direction); ``0``: one signed
        variable (a Galerkin generator, linear in the control).
    generator : csr_matrix, shape (P, P)
    outflow : ndarray, shape (P,)
        Rate at which each column's mass leaves the domain per unit of this flux (>= 0).
    """

    control: int
    sign: int
    generator: sp.csr_matrix
    outflow: np.ndarray

    @property
    def key(self) -> tuple[int, int]:
        return (self.control, self.sign)

    @property
    def direction(self) -> float:
        """The factor this flux enters the control with: ``u_j v = sum direction * w``."""
        return 1.0 if self.sign == SIGNED else float(self.sign)


@dataclass(frozen=True)
class FlowTerms:
    """What the program needs from a model (all on the full basis of ``P`` functions).

    Attributes
    ----------
    drift : csr_matrix (P, P)
        Generator of ``f`` (``u = 0``), acting on ``v``.
    drift_outflow : ndarray (P,)
    blocks : tuple of FluxBlock
    velocities : ndarray (m + 1, P, n)
        Learned velocity of every flow (``u = 0``, ``u = e_j``) at every centre.
    counts_losses : bool
        True when mass the model sends into blocked centres or out through the faces is
        *counted* (the chain: such rows are dropped, the inflow is budgeted and charged);
        False when the Liouville rows of blocked centres are kept as equalities (the
        Galerkin program of the paper: the density there is zero and so is its net inflow).
    """

    drift: sp.csr_matrix
    drift_outflow: np.ndarray
    blocks: tuple
    velocities: np.ndarray
    counts_losses: bool

    @property
    def n_controls(self) -> int:
        return self.velocities.shape[0] - 1


@runtime_checkable
class OperatorModel(Protocol):
    """What every fitted backend model provides."""

    method: str
    dt: float
    diagnostics: dict
    velocities: np.ndarray
    discretisation: str

    @property
    def n_basis(self) -> int: ...

    @property
    def n_controls(self) -> int: ...

    def mass_weights(self) -> np.ndarray: ...

    def flow_terms(self, forward_only: tuple[int, ...] = ()) -> FlowTerms: ...

    def save(self, path) -> None: ...


@dataclass(frozen=True)
class Backend:
    """A registry entry: how to build the estimator and load its model.

    ``make(basis, options)`` builds the estimator from the ``operators`` section of a
    config (every key it does not know is an error); ``load(path)`` reads its model.
    """

    name: str
    make: Callable[[GaussianRBFGrid, Mapping], object]
    load: Callable[[object], OperatorModel]
    keys: tuple[str, ...] = field(default=())
