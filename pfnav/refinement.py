"""Resolution where it matters: a fine grid restricted to the corridor a coarse solution uses.

Solve on a coarse grid, keep the cells its density uses, solve again on a finer grid
whose centres outside that *corridor* are walls. The walls enter the one program of
every backend (:func:`pfnav.program.build_problem`) as an obstacle, :class:`CorridorWall`:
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

Only the corridor needs data: :func:`corridor_samples` keeps the snapshots that lie in
the corridor grown by the kernel's reach and a thin sprinkle elsewhere (the velocity
estimate needs a sample within every centre's window; the walls' velocities are never
used).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation, binary_erosion, maximum_filter, minimum_filter

from pfnav.basis import GaussianRBFGrid
from pfnav.dynamics import SnapshotData
from pfnav.errors import InputError
from pfnav.sets import Disc

__all__ = ["CorridorWall", "RefinementSettings", "corridor_mask", "corridor_samples"]


def _planar(basis: GaussianRBFGrid, name: str) -> None:
    if basis.dim != 2 or basis.periodic:
        raise InputError(
            f"{name} has {basis.dim} coordinates (periodic {list(basis.periodic)}); expected a "
            "planar, non-periodic grid (the single integrator's)"
        )


def nearest_cell(basis: GaussianRBFGrid, x) -> np.ndarray:
    """Grid index ``(N, 2)`` of the centre nearest to each point of ``x`` (``(N, >=2)``),
    clipped to the grid."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return np.column_stack(
        [
            np.clip(
                np.rint((x[:, i] - basis.axes[i][0]) / basis.spacing[i]).astype(int),
                0,
                basis.shape[i] - 1,
            )
            for i in range(2)
        ]
    )


@dataclass(frozen=True)
class RefinementSettings:
    """How the corridor is drawn (module docstring); lengths in fine cells."""

    density_fraction: float = 0.01
    dilation_cells: int = 3
    b_variation: float = 0.2
    variation_reach_cells: int = 6
    sprinkle_per_cell: float = 1.0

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
        if not (np.isfinite(self.sprinkle_per_cell) and self.sprinkle_per_cell > 0):
            raise InputError(
                f"sprinkle_per_cell {self.sprinkle_per_cell!r}; expected a number > 0 (every "
                "centre's velocity window needs a sample)"
            )

    @classmethod
    def from_config(cls, spec: dict) -> RefinementSettings:
        keys = ("density_fraction", "dilation_cells", "b_variation", "variation_reach_cells")
        kw = {k: spec[k] for k in keys if k in spec}
        if "sprinkle_per_cell" in spec:
            kw["sprinkle_per_cell"] = float(spec["sprinkle_per_cell"])
        return cls(**kw)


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
    idx = nearest_cell(coarse, centres)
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

    Duck-types :class:`pfnav.sets.Disc`'s ``contains(points, margin)`` (what
    :func:`pfnav.program.build_problem` asks of an obstacle): a point is in the wall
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
        idx = nearest_cell(self.fine, x)
        return ~inside[idx[:, 0], idx[:, 1]]

    def towards(self, x) -> np.ndarray:
        raise InputError(
            "a corridor wall has no centre to approach; expected obstacle_layers = 0 with "
            "refinement"
        )


def corridor_samples(
    data: SnapshotData,
    fine: GaussianRBFGrid,
    mask,
    *,
    samples_per_cell: float,
    sprinkle_per_cell: float,
    seed: int,
) -> SnapshotData:
    """The snapshots the corridor's velocity estimates need.

    Keeps every sample whose nearest fine centre is within the kernel's reach (the
    basis cut-off, in cells) of the corridor, and outside it a seeded random subset of
    ``sprinkle_per_cell / samples_per_cell`` of the samples (about ``sprinkle_per_cell``
    per wall cell), so that every centre's window holds a sample.
    """
    mask = np.asarray(mask, dtype=bool).reshape(fine.shape)
    reach = int(np.max(np.ceil(fine.cutoff * fine.sigma / fine.spacing)))
    grown = binary_dilation(mask, np.ones((3, 3), dtype=bool), iterations=max(reach, 1))
    idx = nearest_cell(fine, data.x)
    near = grown[idx[:, 0], idx[:, 1]]
    keep_rate = min(1.0, float(sprinkle_per_cell) / float(samples_per_cell))
    rng = np.random.default_rng(int(seed))
    keep = near | (rng.random(data.x.shape[0]) < keep_rate)
    return SnapshotData(x=data.x[keep], y=data.y[:, keep], dt=data.dt)
