"""Resolution where it matters: a fine grid restricted to the corridor a coarse solution uses.

Solve on a coarse grid, keep the cells its density uses, solve again on a finer grid
whose centres outside that *corridor* are walls. The walls enter the one program of
every backend (:func:`pfnav.program.problem.build_problem`) as an obstacle, :class:`CorridorWall`:
their centres are dropped from the chain's unknowns, mass flowing into them is counted
as collision and ``collision_budget = 0`` forbids it, so the fine program's variables
and its solve scale with the corridor, not with the fine grid.

The corridor (:func:`corridor_mask`), on the fine grid of centres:

- the *support* of the coarse solution: fine centres whose nearest coarse centre has
  ``v_k >= density_fraction * max v`` (for the chain ``v_k`` is the expected time spent
  in the coarse cell);
- dilated by ``dilation_cells`` fine cells (room for the fine path to move off the
  coarse one);
- plus, within ``variation_reach_cells`` fine cells of the support, the centres where
  ``b`` varies fast: the range of ``b`` over the 3 x 3 fine cells around a centre is at
  least ``b_variation`` times the range of ``b`` over the map (valleys and ridges the
  coarse grid averages away);
- plus the initial discs (all of h0's mass must have a cell) and the target's centres.

A corridor can also come from a reference path instead of a coarse solve
(:func:`path_corridor`: the fine centres within a half-width of the path, e.g. the fast
marching optimum on the map's own cells, which sees passages no coarse grid resolves),
and its data can be drawn in the corridor only (:func:`corridor_snapshots`), so that a
fine grid of 10^6 centres costs data and a solve of the corridor's size.

Only the corridor needs data: :func:`corridor_samples` keeps the snapshots that lie in
the corridor grown by the kernel's reach and the first few of every wall cell (the
velocity estimate needs a sample within every centre's window; the walls' velocities are
never used).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation, binary_erosion, maximum_filter, minimum_filter

from pfnav.errors import InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.world.dynamics import SnapshotData, snapshots_at
from pfnav.world.sets import Disc
from pfnav.world.terrain import nearest_cell

__all__ = [
    "CorridorWall",
    "RefinementSettings",
    "corridor_mask",
    "corridor_samples",
    "corridor_snapshots",
    "path_corridor",
]


def _planar(basis: GaussianRBFGrid, name: str) -> None:
    if basis.dim != 2 or basis.periodic:
        raise InputError(
            f"{name} has {basis.dim} coordinates (periodic {list(basis.periodic)}); expected a "
            "planar, non-periodic grid (the single integrator's)"
        )


@dataclass(frozen=True)
class RefinementSettings:
    """How the corridor is drawn (module docstring); lengths in fine cells."""

    density_fraction: float = 0.01
    dilation_cells: int = 3
    b_variation: float = 0.2
    variation_reach_cells: int = 6
    sprinkle_per_cell: int = 1

    def __post_init__(self):
        if not (np.isfinite(self.density_fraction) and 0 < self.density_fraction < 1):
            raise InputError(
                f"density_fraction {self.density_fraction!r}; expected a fraction 0 < f < 1"
            )
        for name in ("dilation_cells", "variation_reach_cells"):
            val = getattr(self, name)
            if int(val) != val or val < 0:
                raise InputError(f"{name} {val!r}; expected an integer >= 0")
        if not (np.isfinite(self.b_variation) and self.b_variation > 0):
            raise InputError(f"b_variation {self.b_variation!r}; expected a number > 0")
        if int(self.sprinkle_per_cell) != self.sprinkle_per_cell or self.sprinkle_per_cell < 1:
            raise InputError(
                f"sprinkle_per_cell {self.sprinkle_per_cell!r}; expected an integer >= 1 (every "
                "centre's velocity window needs a sample)"
            )

    @classmethod
    def from_config(cls, spec: dict) -> RefinementSettings:
        keys = (
            "density_fraction",
            "dilation_cells",
            "b_variation",
            "variation_reach_cells",
            "sprinkle_per_cell",
        )
        return cls(**{k: spec[k] for k in keys if k in spec})


def corridor_mask(
    coarse: GaussianRBFGrid,
    v,
    fine: GaussianRBFGrid,
    traversability: Callable[[np.ndarray], np.ndarray],
    *,
    settings: RefinementSettings = RefinementSettings(),
    keep: Sequence[Disc] = (),
) -> np.ndarray:
    """Fine centres in the corridor, a boolean mask of shape ``(P_fine,)`` (C order).

    Parameters
    ----------
    coarse : GaussianRBFGrid
        The coarse grid ``v`` lives on.
    v : ndarray (P_coarse,)
        The coarse solution's density coefficients / cell times (>= 0).
    fine : GaussianRBFGrid
        The grid to refine onto (same domain).
    traversability : callable
        ``b(x)`` for points ``(N, 2)``, sampled at the fine centres.
    settings : RefinementSettings
    keep : sequence of Disc
        Discs whose fine centres always belong to the corridor (h0's discs, the target).
    """
    _planar(coarse, "the coarse grid")
    _planar(fine, "the fine grid")
    if not (
        np.allclose(coarse.domain.lower, fine.domain.lower)
        and np.allclose(coarse.domain.upper, fine.domain.upper)
    ):
        raise InputError("the coarse and the fine grid cover different domains; expected one")
    v = np.asarray(v, dtype=float)
    if v.shape != (coarse.size,) or not np.all(np.isfinite(v)) or np.any(v < 0):
        raise InputError(f"v has shape {v.shape}; expected ({coarse.size},) finite values >= 0")
    if not v.max() > 0:
        raise InputError("the coarse solution has no mass (v = 0); expected a solved program")
    centres = fine.centres
    idx = nearest_cell(coarse.axes, coarse.spacing, centres)
    coarse_v = v.reshape(coarse.shape)[idx[:, 0], idx[:, 1]]
    support = (coarse_v >= settings.density_fraction * v.max()).reshape(fine.shape)
    square = np.ones((3, 3), dtype=bool)
    mask = support.copy()
    if settings.dilation_cells:
        mask = binary_dilation(support, square, iterations=int(settings.dilation_cells))
    b = np.asarray(traversability(centres), dtype=float).reshape(fine.shape)
    b_range = float(b.max() - b.min())
    if b_range > 0 and settings.variation_reach_cells:
        local = maximum_filter(b, size=3, mode="nearest") - minimum_filter(
            b, size=3, mode="nearest"
        )
        near = binary_dilation(support, square, iterations=int(settings.variation_reach_cells))
        mask |= near & (local >= settings.b_variation * b_range)
    for disc in keep:
        mask |= disc.contains(centres).reshape(fine.shape)
    return mask.ravel()


class CorridorWall:
    """The fine grid's centres outside a corridor as an obstacle of the program.

    Duck-types :class:`pfnav.world.sets.Disc`'s ``contains(points, margin)`` (what
    :func:`pfnav.program.problem.build_problem` asks of an obstacle): a point is in the wall
    when the fine centre nearest to it is outside the corridor; ``margin > 0`` shrinks
    the corridor by ``ceil(margin / spacing)`` cells (an inflated wall).

    Parameters
    ----------
    fine : GaussianRBFGrid
    mask : ndarray (P_fine,) of bool
        :func:`corridor_mask`.
    """

    dims = (0, 1)

    def __init__(self, fine: GaussianRBFGrid, mask):
        _planar(fine, "the fine grid")
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (fine.size,):
            raise InputError(f"corridor mask has shape {mask.shape}; expected ({fine.size},)")
        self.fine = fine
        self.mask = mask

    @property
    def n_inside(self) -> int:
        return int(self.mask.sum())

    def contains(self, x, margin: float = 0.0) -> np.ndarray:
        """Mask of points in the wall, shape ``(N,)``."""
        inside = self.mask.reshape(self.fine.shape)
        if margin > 0:
            cells = int(np.ceil(margin / float(np.min(self.fine.spacing)) - 1e-9))
            inside = binary_erosion(inside, np.ones((3, 3), dtype=bool), iterations=cells)
        idx = nearest_cell(self.fine.axes, self.fine.spacing, x)
        return ~inside[idx[:, 0], idx[:, 1]]

    def towards(self, x) -> np.ndarray:
        raise InputError(
            "a corridor wall has no centre to approach; expected obstacle_layers = 0 with "
            "refinement"
        )


def corridor_samples(
    data: SnapshotData, fine: GaussianRBFGrid, mask, *, sprinkle_per_cell: int
) -> SnapshotData:
    """The snapshots the corridor's velocity estimates need.

    Keeps every sample whose nearest fine centre is within the kernel's reach (the
    basis cut-off, in cells) of the corridor, so the estimates at the corridor's centres
    are those of the full data; elsewhere the first ``sprinkle_per_cell`` samples of each
    wall cell (the centre's own nearest-centre cell), so that every centre's window holds
    a sample (the walls' velocities are never used).
    """
    k = int(sprinkle_per_cell)
    if k != sprinkle_per_cell or k < 1:
        raise InputError(f"sprinkle_per_cell {sprinkle_per_cell!r}; expected an integer >= 1")
    mask = np.asarray(mask, dtype=bool).reshape(fine.shape)
    reach = int(np.max(np.ceil(fine.cutoff * fine.sigma / fine.spacing)))
    grown = binary_dilation(mask, np.ones((3, 3), dtype=bool), iterations=max(reach, 1))
    idx = nearest_cell(fine.axes, fine.spacing, data.x)
    near = grown[idx[:, 0], idx[:, 1]]
    cell = np.ravel_multi_index((idx[:, 0], idx[:, 1]), fine.shape)
    order = np.argsort(cell, kind="stable")
    sorted_cells = cell[order]
    first = np.searchsorted(sorted_cells, sorted_cells, side="left")
    rank = np.empty(cell.size, dtype=int)
    rank[order] = np.arange(cell.size) - first
    keep = near | (rank < k)
    return SnapshotData(x=data.x[keep], y=data.y[:, keep], dt=data.dt)


def path_corridor(
    fine: GaussianRBFGrid, path, half_width: float, keep: Sequence = ()
) -> np.ndarray:
    """Fine centres within ``half_width`` of a polyline ``path`` ``(K, 2)`` (the grid's
    units), plus the centres of the ``keep`` sets; a boolean mask ``(P_fine,)`` (C order).

    Computed as the distance transform of the path's cells on the fine grid (exact up to
    half a cell), so its cost is that of the grid, not of the path times the grid.
    """
    from scipy.ndimage import distance_transform_edt

    _planar(fine, "the fine grid")
    path = np.atleast_2d(np.asarray(path, dtype=float))
    if path.ndim != 2 or path.shape[1] < 2 or len(path) < 1 or not np.all(np.isfinite(path)):
        raise InputError(f"path of shape {path.shape}; expected (K, 2) finite points")
    if not half_width > 0:
        raise InputError(f"corridor half-width {half_width!r}; expected a positive length")
    # the path densified to half a cell, so every cell it crosses is marked
    step = 0.5 * float(np.min(fine.spacing))
    seg = np.diff(path[:, :2], axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(int))
    t = np.concatenate([np.arange(k) / k for k in n])
    starts = np.repeat(path[:-1, :2], n, axis=0)
    dense = np.vstack([starts + t[:, None] * np.repeat(seg, n, axis=0), path[-1:, :2]])
    on_path = np.ones(fine.shape, dtype=bool)
    idx = nearest_cell(fine.axes, fine.spacing, dense)
    on_path[idx[:, 0], idx[:, 1]] = False
    dist = distance_transform_edt(on_path, sampling=tuple(fine.spacing[:2]))
    mask = dist <= half_width
    for disc in keep:
        mask |= disc.contains(fine.centres).reshape(fine.shape)
    return mask.ravel()


def corridor_snapshots(
    dynamics, fine: GaussianRBFGrid, mask, samples_per_cell: int, dt: float, seed: int
) -> SnapshotData:
    """Snapshots drawn where a corridor's estimates need them: ``samples_per_cell``
    uniform samples in every cell of the corridor grown by the kernel's reach (the basis
    cut-off, in cells), one at the centre of every other cell (each window needs a sample;
    the walls' velocities are never used), each stepped once with ``u = 0`` and with
    ``u = e_j`` as :func:`pfnav.world.dynamics.generate_snapshots` does (noise-free).
    """
    k = int(samples_per_cell)
    if k != samples_per_cell or k < 1:
        raise InputError(f"samples per cell {samples_per_cell!r}; expected an integer >= 1")
    _planar(fine, "the fine grid")
    mask = np.asarray(mask, dtype=bool).reshape(fine.shape)
    reach = int(np.max(np.ceil(fine.cutoff * fine.sigma / fine.spacing)))
    grown = binary_dilation(mask, np.ones((3, 3), dtype=bool), iterations=max(reach, 1))
    centres = fine.centres
    dense = centres[grown.ravel()]
    rng = np.random.default_rng([int(seed), 3])
    half = 0.5 * fine.spacing[:2]
    x = np.repeat(dense, k, axis=0) + rng.uniform(-1.0, 1.0, (dense.shape[0] * k, 2)) * half
    x = np.vstack([np.clip(x, fine.domain.lower, fine.domain.upper), centres[~grown.ravel()]])
    return snapshots_at(dynamics, fine.domain, x, dt, seed)
