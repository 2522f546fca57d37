"""The move graph of the chain's MDP (:mod:`pfnav.program.mdp`): which centres can reach the sink,
in how many moves, and which moves spill mass into dropped centres."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

#: a column sum below this (relative to the diagonal) counts as mass leaving the chain
ZERO = 1e-12


def spills(gen: sp.csc_matrix, outside: np.ndarray) -> np.ndarray:
    """Columns of ``gen`` that move mass into a centre of ``outside``, shape ``(n,)``."""
    into = gen[outside]
    return np.asarray((into > 0).sum(axis=0)).ravel() > 0


def reachable_centres(gens, allowed: np.ndarray, trapped: np.ndarray, needs=()) -> np.ndarray:
    """Centres from which an allowed policy reaches the sink with probability one.

    A centre qualifies when some allowed block moves mass from it to the sink (its column
    sums below zero: mass leaves the chain's rows) or to a qualifying centre, and neither the
    drift nor that block sends mass to a centre that does not qualify (fixed point).
    ``gens``: drift first, then the blocks, all ``(n, n)``. ``needs``: triples ``(block,
    partner, where)``: ``block`` is usable only where ``partner`` is, at the centres of the
    mask ``where`` ``(n,)`` (the curvature cone: no turn without driving forward; a
    no-approach row: no move towards a face without the opposite one).
    """
    keep = ~trapped
    while True:
        outside = ~keep
        usable = [allowed[b] & keep & ~spills(g, outside) for b, g in enumerate(gens[1:])]
        usable = couple(usable, needs)
        drift_ok = keep & ~spills(gens[0], outside)
        use = [drift_ok, *usable]
        sources = np.any([leaves_chain(g) & u for g, u in zip(gens, use, strict=True)], axis=0)
        reached = np.isfinite(moves_to(gens, use, sources))
        new_keep = keep & reached & drift_ok
        if np.array_equal(new_keep, keep):
            return keep
        keep = new_keep


def leaves_chain(gen: sp.spmatrix) -> np.ndarray:
    """Columns of ``gen`` whose moves take mass out of its rows (to the sink), ``(n,)``."""
    return np.asarray(gen.sum(axis=0)).ravel() < -ZERO * np.abs(gen.diagonal())


def move_graph(gens, usable) -> sp.csr_matrix:
    """``A[i, k] = 1`` where a generator of ``gens`` usable at ``k`` moves mass from ``k`` to
    ``i != k``; shape ``(n, n)``."""
    n = gens[0].shape[0]
    rows, cols = [], []
    for gen, use in zip(gens, usable, strict=True):
        c = gen.tocoo()
        keep = (c.data > 0) & (c.row != c.col) & use[c.col]
        rows.append(c.row[keep])
        cols.append(c.col[keep])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    return sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))


def moves_to(gens, usable, sources: np.ndarray) -> np.ndarray:
    """Fewest usable moves from each centre to one of ``sources`` (inf: none), ``(n,)``."""
    n = gens[0].shape[0]
    if not np.any(sources):
        return np.full(n, np.inf)
    # A[i, k] (a move k -> i) read as the edge i -> k: a search from the sources backwards
    dist = dijkstra(
        move_graph(gens, usable),
        directed=True,
        indices=np.flatnonzero(sources),
        unweighted=True,
        min_only=True,
    )
    return np.asarray(dist, dtype=float)


def nearest_target(gen: sp.spmatrix, dist: np.ndarray) -> np.ndarray:
    """Per column ``k`` the smallest ``dist`` over the centres ``gen`` moves mass to, ``(n,)``."""
    c = gen.tocoo()
    move = (c.data > 0) & (c.row != c.col)
    out = np.full(gen.shape[1], np.inf)
    np.minimum.at(out, c.col[move], dist[c.row[move]])
    return out


def couple(usable, needs):
    """``usable`` (one ``(n,)`` mask per block) with every block of ``needs`` (triples of
    :func:`reachable_centres`) cleared where its partner is not usable."""
    out = [np.array(u, dtype=bool) for u in usable]
    for block, partner, where in needs:
        out[block] &= ~where | out[partner]
    return out
