"""Gaussian radial basis functions on a uniform grid of centres, evaluated sparsely.

``psi_k(x) = exp(-sum_i (x_i - c_ki)^2 / (2 sigma_i^2))`` with ``sigma_i = sigma_factor *
d_i``, ``d_i`` the grid spacing along coordinate ``i`` (paper Sec. V: ``sigma = 0.5 d``).
This is the *paper's* scale convention; the authors' public code writes ``exp(-r^2/s^2)``,
i.e. ``s = sqrt(2) sigma``.

Sparse evaluation: ``psi_k(x)`` is set to zero where the scaled distance
``sqrt(sum_i ((x_i - c_ki) / sigma_i)^2)`` exceeds ``cutoff``. The truncation error of each
function is at most ``exp(-cutoff^2 / 2)`` of its peak (3.4e-4 for the default 4).

Periodic coordinates (the Dubins heading) have ``n_i`` centres spaced ``period / n_i``
with no duplicate end point, and distances taken modulo the period, so the basis is smooth
across the wrap.

Array layout: points ``(N, n)``; ``evaluate`` returns a CSR matrix ``(N, P)`` with one row
per point and one column per basis function (centres ordered as ``numpy.ravel_multi_index``
of the grid index, C order: the last coordinate varies fastest).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pfnav.errors import InputError
from pfnav.sets import Box, as_points


class GaussianRBFGrid:
    """Gaussian RBFs with centres on a uniform grid over a box.

    Parameters
    ----------
    domain : Box
        The state box; its ``periodic`` coordinates get periodic centres.
    shape : tuple of int, length n
        Number of centres along each coordinate.
    sigma_factor : float
        ``sigma_i = sigma_factor * spacing_i``.
    cutoff : float
        Truncation radius in units of sigma.
    """

    def __init__(self, domain: Box, shape, sigma_factor: float = 0.5, cutoff: float = 4.0):
        shape = tuple(int(s) for s in shape)
        if len(shape) != domain.dim or min(shape) < 2:
            raise InputError(
                f"basis shape {shape}; expected {domain.dim} counts, each >= 2, "
                f"for a {domain.dim}-dimensional domain"
            )
        if not (sigma_factor > 0 and cutoff > 0):
            raise InputError(
                f"sigma_factor={sigma_factor!r}, cutoff={cutoff!r}; expected positive numbers"
            )
        self.domain = domain
        self.shape = shape
        self.sigma_factor = float(sigma_factor)
        self.cutoff = float(cutoff)
        self.periodic = tuple(domain.periodic)
        axes, spacing = [], []
        for i, n in enumerate(shape):
            lo, hi = domain.lower[i], domain.upper[i]
            if i in self.periodic:
                d = (hi - lo) / n
                axes.append(lo + d * np.arange(n))
            else:
                d = (hi - lo) / (n - 1)
                axes.append(np.linspace(lo, hi, n))
            spacing.append(d)
        self.axes = axes
        self.spacing = np.array(spacing)
        self.sigma = self.sigma_factor * self.spacing
        # stencil half-width (in grid steps) that holds every centre within the cutoff
        self._half = np.ceil(self.cutoff * self.sigma / self.spacing).astype(int)

    @property
    def dim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        """Number of basis functions ``P``."""
        return int(np.prod(self.shape))

    @property
    def centres(self) -> np.ndarray:
        """Centres, shape ``(P, n)``, in column order of :meth:`evaluate`."""
        grids = np.meshgrid(*self.axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)

    def evaluate(self, x) -> sp.csr_matrix:
        """Sparse basis matrix ``Psi``, shape ``(N, P)``: ``Psi[i, k] = psi_k(x_i)``."""
        x = as_points(x, self.dim, "points")
        n_points = x.shape[0]
        idx_parts, val_parts, r2_parts = [], [], []
        for i, n in enumerate(self.shape):
            offsets = np.arange(-self._half[i], self._half[i] + 1)
            t = (x[:, i] - self.axes[i][0]) / self.spacing[i]
            idx = np.rint(t).astype(np.int64)[:, None] + offsets[None, :]
            delta = x[:, i][:, None] - (self.axes[i][0] + idx * self.spacing[i])
            if i in self.periodic:
                idx = np.mod(idx, n)
                valid = np.ones_like(idx, dtype=bool)
            else:
                valid = (idx >= 0) & (idx < n)
                idx = np.clip(idx, 0, n - 1)
            z2 = (delta / self.sigma[i]) ** 2
            idx_parts.append(idx)
            val_parts.append(valid)
            r2_parts.append(z2)
        # outer combination over coordinates: (N, s_1, ..., s_n) stencils
        flat = np.zeros((n_points,) + (1,) * self.dim, dtype=np.int64)
        r2 = np.zeros_like(flat, dtype=float)
        valid = np.ones_like(flat, dtype=bool)
        for i in range(self.dim):
            shape = [n_points] + [1] * self.dim
            shape[i + 1] = -1
            flat = flat * self.shape[i] + idx_parts[i].reshape(shape)
            r2 = r2 + r2_parts[i].reshape(shape)
            valid = valid & val_parts[i].reshape(shape)
        keep = valid & (r2 <= self.cutoff**2)
        values = np.where(keep, np.exp(-0.5 * r2), 0.0).reshape(n_points, -1)
        cols = flat.reshape(n_points, -1)
        stencil = cols.shape[1]
        indptr = np.arange(0, n_points * stencil + 1, stencil)
        psi = sp.csr_matrix((values.ravel(), cols.ravel(), indptr), shape=(n_points, self.size))
        psi.eliminate_zeros()
        if any(2 * self._half[i] + 1 > self.shape[i] for i in self.periodic):
            psi.sum_duplicates()  # the stencil wraps onto itself on a short periodic axis
        return psi

    def __call__(self, x) -> np.ndarray:
        """Dense basis matrix, shape ``(N, P)`` (for few points)."""
        return self.evaluate(x).toarray()

    def quadrature(self, points_per_spacing: int = 3) -> tuple[np.ndarray, float]:
        """Midpoint-rule nodes over the domain and their common weight.

        Returns ``nodes`` of shape ``(N_q, n)`` (cell midpoints of a grid with
        ``points_per_spacing`` cells per centre spacing) and the cell volume.
        """
        k = int(points_per_spacing)
        if k < 1:
            raise InputError(f"points_per_spacing={points_per_spacing!r}; expected an int >= 1")
        axes, volume = [], 1.0
        for i in range(self.dim):
            lo, hi = self.domain.lower[i], self.domain.upper[i]
            n_cells = int(np.ceil((hi - lo) / self.spacing[i] * k))
            h = (hi - lo) / n_cells
            axes.append(lo + h * (np.arange(n_cells) + 0.5))
            volume *= h
        grids = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1), volume
