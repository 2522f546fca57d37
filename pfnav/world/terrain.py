"""Traversability maps ``b(x) >= 0`` on the position plane.

Every map is a callable ``b(x)`` taking states of shape ``(N, n)`` (only the position
coordinates ``x[:, 0]``, ``x[:, 1]`` are read) and returning ``(N,)``.

Grid convention (stated once, used everywhere): a grid of values has shape ``(n1, n2)``
with **axis 0 along x1 and axis 1 along x2** (``numpy.meshgrid(..., indexing="ij")``),
cell centres spaced uniformly over ``extent = (x1_min, x1_max, x2_min, x2_max)`` with the
first and last centres on the extent's edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from pfnav.errors import InputError
from pfnav.world.sets import Disc


def check_traversability_values(values, name: str = "traversability") -> np.ndarray:
    """Return ``values`` as a float array after checking it is finite and non-negative."""
    values = np.asarray(values, dtype=float)
    bad = ~np.isfinite(values)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(
            f"{name} has a non-finite value {float(values[idx])} at index {idx}; "
            "expected finite values >= 0"
        )
    if np.any(values < 0):
        idx = tuple(int(i) for i in np.argwhere(values < 0)[0])
        raise InputError(
            f"{name} has a negative value {values[idx]:g} at index {idx}; expected values >= 0"
        )
    return values


def grid_axes(shape: tuple[int, int], extent) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre coordinates ``(x1, x2)`` of a grid of ``shape`` over ``extent``."""
    x1min, x1max, x2min, x2max = (float(e) for e in extent)
    if not (x1max > x1min and x2max > x2min):
        raise InputError(f"extent {tuple(extent)}; expected (x1_min < x1_max, x2_min < x2_max)")
    return np.linspace(x1min, x1max, shape[0]), np.linspace(x2min, x2max, shape[1])


def nearest_cell(axes, spacing, x) -> np.ndarray:
    """Index of the cell centre nearest to each point, clipped to the grid.

    Parameters
    ----------
    axes : sequence of ndarray
        Evenly spaced centre coordinates; ``axes[0]`` along x1, ``axes[1]`` along x2 (more
        axes, as a basis's heading, are ignored).
    spacing : sequence of float
        The spacing of ``axes[0]`` and ``axes[1]``.
    x : array_like, shape (N, >= 2) or (2,)
        Points, position in the first two columns.

    Returns
    -------
    ndarray of int, shape (N, 2)
        ``(i, j)`` per point: ``round((x_k - axes[k][0]) / spacing[k])`` clipped to the axis.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return np.column_stack(
        [
            np.clip(np.rint((x[:, k] - axes[k][0]) / spacing[k]).astype(int), 0, len(axes[k]) - 1)
            for k in range(2)
        ]
    )


class GridTraversability:
    """Traversability from a grid of values, bilinearly interpolated.

    Parameters
    ----------
    values : array_like, shape (n1, n2)
        Cell values, axis 0 along x1 (see the module docstring).
    extent : (x1_min, x1_max, x2_min, x2_max)
        Coordinates of the first and last cell centres.

    Outside the extent the nearest edge value is used.
    """

    def __init__(self, values, extent):
        values = check_traversability_values(values)
        if values.ndim != 2 or min(values.shape) < 2:
            raise InputError(
                f"traversability grid has shape {values.shape}; expected (n1, n2) with n1, n2 >= 2"
            )
        self.values = values
        self.extent = tuple(float(e) for e in extent)
        self.axes = grid_axes(values.shape, self.extent)
        self._interp = RegularGridInterpolator(self.axes, values, method="linear")

    def __call__(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        p = np.column_stack(
            [
                np.clip(x[:, 0], self.axes[0][0], self.axes[0][-1]),
                np.clip(x[:, 1], self.axes[1][0], self.axes[1][-1]),
            ]
        )
        return self._interp(p)


@dataclass(frozen=True)
class GaussianHills:
    """Smooth synthetic elevation: a sum of Gaussian hills (positive) and pits (negative).

    ``elevation(x) = sum_i a_i exp(-|p - c_i|^2 / (2 s_i^2))`` over the position ``p``;
    the traversability is the elevation normalised to ``[0, 1]`` over ``extent``
    (``(e - min) / (max - min)`` on a 201 x 201 grid), so it is a normalised elevation
    map as in the paper.
    """

    centres: tuple[tuple[float, float], ...]
    heights: tuple[float, ...]
    widths: tuple[float, ...]
    extent: tuple[float, float, float, float]

    def elevation(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        p = x[:, :2]
        out = np.zeros(p.shape[0])
        for c, a, s in zip(self.centres, self.heights, self.widths, strict=True):
            out += a * np.exp(-np.sum((p - np.asarray(c)) ** 2, axis=1) / (2 * s**2))
        return out

    def __post_init__(self):
        g1, g2 = grid_axes((201, 201), self.extent)
        pts = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
        e = self.elevation(pts)
        if not e.max() > e.min():
            raise InputError("terrain elevation is constant over the extent; expected some relief")
        # cached normalisation range (frozen dataclass, so set it past __setattr__)
        object.__setattr__(self, "_range", (float(e.min()), float(e.max())))

    def __call__(self, x) -> np.ndarray:
        lo, hi = self._range
        return np.clip((self.elevation(x) - lo) / (hi - lo), 0.0, 1.0)

    @classmethod
    def from_config(cls, spec, extent) -> GaussianHills:
        hills = spec["hills"]
        return cls(
            centres=tuple(tuple(h["centre"]) for h in hills),
            heights=tuple(float(h["height"]) for h in hills),
            widths=tuple(float(h["width"]) for h in hills),
            extent=tuple(extent),
        )


class ZeroOnTarget:
    """``b(x) * s(x)``: a map forced to zero on the target disc.

    ``s`` rises smoothly (cubic smoothstep) from 0 on the target's boundary to 1 at
    ``blend`` beyond it, so the map stays continuous and is exactly zero on ``XT``
    (the paper's definition requires ``b = 0`` on the target).
    """

    def __init__(self, base, target: Disc, blend: float):
        if blend < 0:
            raise InputError(f"blend width {blend!r}; expected >= 0")
        self.base = base
        self.target = target
        self.blend = float(blend)

    def __call__(self, x) -> np.ndarray:
        d = self.target.signed_distance(x)
        if self.blend == 0:
            s = (d > 0).astype(float)
        else:
            z = np.clip(d / self.blend, 0.0, 1.0)
            s = z * z * (3 - 2 * z)
        return self.base(x) * s


def sample_on_grid(b, extent, shape: tuple[int, int]) -> np.ndarray:
    """Evaluate a map on the cell centres of a grid, shape ``(n1, n2)`` (axis 0 = x1)."""
    g1, g2 = grid_axes(shape, extent)
    pts = np.stack(np.meshgrid(g1, g2, indexing="ij"), axis=-1).reshape(-1, 2)
    return check_traversability_values(b(pts).reshape(shape))


def resample_axis(values: np.ndarray, x_fine: np.ndarray, x_coarse: np.ndarray, axis: int):
    """Values of a grid along one axis at the cell centres ``x_coarse`` (uniform, increasing).

    Where the fine cells are smaller than the coarse ones, each coarse value is the mean of
    the fine values whose centres fall in its cell ``[x - h/2, x + h/2)`` (a block average:
    ``np.add.reduceat`` over contiguous runs, one pass over the grid); otherwise the fine
    values are interpolated linearly (a coarse cell would hold no fine centre).

    Parameters
    ----------
    values : ndarray, shape (..., n, ...)
        ``n = x_fine.size`` along ``axis``.
    x_fine : ndarray, shape (n,)
        Uniform, increasing fine cell centres.
    x_coarse : ndarray, shape (m,)
        Uniform, increasing coarse cell centres, ``m >= 1``, inside ``[x_fine[0], x_fine[-1]]``
        up to half a coarse cell.
    axis : int

    Returns
    -------
    ndarray, ``values``'s shape with ``m`` along ``axis``
    """
    d_fine = float(x_fine[1] - x_fine[0])
    if x_coarse.size < 2:
        raise InputError(f"{x_coarse.size} output cells; expected at least 2 along each axis")
    h = float(x_coarse[1] - x_coarse[0])
    values = np.moveaxis(values, axis, 0)
    shape = (-1, *([1] * (values.ndim - 1)))
    counts = None
    if d_fine < h:
        edges = x_coarse[0] - 0.5 * h + h * np.arange(x_coarse.size)
        starts = np.searchsorted(x_fine, edges, side="left")
        starts[0] = 0  # fine centres left of the first coarse edge join the first cell
        counts = np.diff(np.append(starts, x_fine.size))
    if counts is not None and counts.min() > 0:
        out = np.add.reduceat(values, starts, axis=0) / counts.reshape(shape)
    else:  # linear interpolation along axis 0 (the grid's other axes broadcast)
        t = np.clip((x_coarse - x_fine[0]) / d_fine, 0.0, x_fine.size - 1.0)
        i = np.minimum(t.astype(int), x_fine.size - 2)
        s = (t - i).reshape(shape)
        out = (1 - s) * values[i] + s * values[i + 1]
    return np.moveaxis(out, 0, axis)


def cell_averages(values, extent, axes_out) -> np.ndarray:
    """A grid seen at coarser cell centres: block averages of its cells (or, along an axis
    where the grid is the coarser one, linear interpolation), shape ``(m1, m2)``.

    This is how the convex program sees a map of any size: through its values on the
    quadrature cells, computed in one vectorised pass over the map (no map-sized array per
    basis function). Where the map's cells are the larger ones the result is the bilinear
    interpolant at ``axes_out``, as :class:`GridTraversability` gives.

    Parameters
    ----------
    values : array_like, shape (n1, n2)
        Axis 0 along x1 (module docstring).
    extent : (x1_min, x1_max, x2_min, x2_max)
        First and last cell centres of ``values``.
    axes_out : (ndarray (m1,), ndarray (m2,))
        Uniform, increasing centres of the output cells (e.g. the program's quadrature axes).

    Returns
    -------
    ndarray, shape (m1, m2)
    """
    values = check_traversability_values(values)
    a1, a2 = grid_axes(values.shape, extent)
    out = resample_axis(values, a1, np.asarray(axes_out[0], dtype=float), 0)
    return resample_axis(out, a2, np.asarray(axes_out[1], dtype=float), 1)
