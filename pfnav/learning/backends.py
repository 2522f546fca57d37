"""The registry of operator backends: ``operators.method`` -> estimator and model.

==========  ============================================================================
``edmd``    plain EDMD (:class:`pfnav.learning.operators.TransferOperatorEstimator`)
``ansdmd``  the paper's A-NSDMD (row-normalised EDMD)
``nsdmd``   exact NSDMD (non-negative, Markov Koopman matrix; :mod:`pfnav.learning.nsdmd`)
``upwind``  the upwind Markov chain (:class:`pfnav.learning.markov.UpwindMarkovEstimator`)
==========  ============================================================================

The Galerkin backends take ``form``: ``"moment"`` (the paper's ``P = U^T``, which propagates
moments ``int psi rho``) or ``"coefficient"`` (``G^-1 U^T G``, which propagates the
coefficients ``v`` of ``rho = Psi^T v``; FORMULATION.md section 3). Every model satisfies
:class:`pfnav.learning.flow_terms.OperatorModel`; ``tests/learning/test_backends.py`` holds the contract
tests each must pass.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.learning.flow_terms import Backend, OperatorModel
from pfnav.learning.markov import CHAIN_BACKENDS
from pfnav.learning.operators import GALERKIN_BACKENDS

#: name -> Backend
BACKENDS: dict[str, Backend] = {b.name: b for b in (*GALERKIN_BACKENDS, *CHAIN_BACKENDS)}


def backend(name: str) -> Backend:
    if name not in BACKENDS:
        raise InputError(f"operators.method={name!r}; expected one of {sorted(BACKENDS)}")
    return BACKENDS[name]


def estimator_from_config(options: Mapping | None, basis: GaussianRBFGrid):
    """The estimator an experiment's ``operators`` section asks for (default ``ansdmd``);
    a key the backend does not take is an error naming it."""
    options = dict(options or {})
    entry = backend(options.pop("method", "ansdmd"))
    unknown = sorted(set(options) - set(entry.keys))
    if unknown:
        raise InputError(
            f"operators.{unknown[0]} is not a setting of operators.method={entry.name!r}; "
            f"expected some of {list(entry.keys)}"
        )
    return entry.make(basis, options)


def make_estimator(method: str, basis: GaussianRBFGrid, **options):
    """``estimator_from_config({"method": method, **options}, basis)``."""
    return estimator_from_config({"method": method, **options}, basis)


def load_model(path) -> OperatorModel:
    """Load any backend's model from the ``.npz`` its ``save`` wrote."""
    with np.load(path) as f:
        if "method" not in f.files:
            raise InputError(
                f"{path} holds no operator model (no 'method'); expected the output of the "
                "operators stage"
            )
        method = str(f["method"])
    return backend(method).load(path)
