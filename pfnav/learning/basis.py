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
from pfnav.world.sets import Box, as_points

#: Stencil entries (points x candidate centres) per chunk of :meth:`GaussianRBFGrid.evaluate`:
#: ~2^21 entries keep its dense intermediates near 100 MB.
CHUNK_ENTRIES = 2**21


def spacing_of(extent, shape) -> float:
    """The larger spacing of a planar grid of ``shape`` centres over ``extent``.

    Parameters
    ----------
    extent : (x1_min, x1_max, x2_min, x2_max)
    shape : sequence of int
        Centres along x1 and x2 (more entries, as a heading's, are ignored); each >= 2.

    Returns
    -------
    float
        ``max((x1_max - x1_min) / (n1 - 1), (x2_max - x2_min) / (n2 - 1))``, file units.
    """
    return max((extent[1] - extent[0]) / (shape[0] - 1), (extent[3] - extent[2]) / (shape[1] - 1))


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

    @property
    def stencil_size(self) -> int:
        """Candidate centres per point (the stencil of centres within the cutoff's box)."""
        return int(np.prod(2 * self._half + 1))

    def default_chunk_size(self) -> int:
        """Points per chunk of :meth:`evaluate`: about :data:`CHUNK_ENTRIES` stencil entries."""
        return max(1, CHUNK_ENTRIES // self.stencil_size)

    def evaluate(self, x, chunk_size: int | None = None) -> sp.csr_matrix:
        """Sparse basis matrix ``Psi``, shape ``(N, P)``: ``Psi[i, k] = psi_k(x_i)``.

        Parameters
        ----------
        x : array_like, shape (N, n)
            Points.
        chunk_size : int, optional
            Points evaluated at a time (default :meth:`default_chunk_size`). Each chunk's
            stencil arrays, shape ``(chunk, stencil_size)``, are the only dense
            intermediates; only the entries within the cutoff are kept, so the memory
            beyond the result is ``O(chunk_size * stencil_size)`` whatever ``N``.

        Returns
        -------
        scipy.sparse.csr_matrix, shape (N, P)
            Entries within the cutoff only, in stencil order within each row. The result
            does not depend on ``chunk_size``.
        """
        x = as_points(x, self.dim, "points")
        chunk = self.default_chunk_size() if chunk_size is None else int(chunk_size)
        if chunk < 1:
            raise InputError(f"chunk_size {chunk_size!r}; expected an int >= 1")
        n_points = x.shape[0]
        if n_points <= chunk:
            return self._evaluate_chunk(x)
        data, indices, counts = [], [], []
        for lo in range(0, n_points, chunk):
            block = self._evaluate_chunk(x[lo : lo + chunk])
            data.append(block.data)
            indices.append(block.indices)
            counts.append(np.diff(block.indptr))
            del block
        indptr = np.zeros(n_points + 1, dtype=np.int64)
        np.cumsum(np.concatenate(counts), out=indptr[1:])
        index_dtype = np.int32 if indptr[-1] < np.iinfo(np.int32).max else np.int64
        return sp.csr_matrix(
            (
                np.concatenate(data),
                np.concatenate(indices).astype(index_dtype, copy=False),
                indptr.astype(index_dtype, copy=False),
            ),
            shape=(n_points, self.size),
        )

    def evaluate_chunks(self, x, chunk_size: int | None = None):
        """Yield ``(start, Psi_chunk)`` over consecutive blocks of the rows of ``x``.

        For reductions that need no full ``Psi`` (a Gram matrix summed chunk by chunk):
        ``Psi_chunk`` is :meth:`evaluate` of ``x[start:start + chunk_size]``.
        """
        x = as_points(x, self.dim, "points")
        chunk = self.default_chunk_size() if chunk_size is None else int(chunk_size)
        if chunk < 1:
            raise InputError(f"chunk_size {chunk_size!r}; expected an int >= 1")
        for lo in range(0, x.shape[0], chunk):
            yield lo, self._evaluate_chunk(x[lo : lo + chunk])

    def _evaluate_chunk(self, x: np.ndarray) -> sp.csr_matrix:
        """:meth:`evaluate` of checked points ``x`` in one piece (dense stencil arrays)."""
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
        keep = (valid & (r2 <= self.cutoff**2)).reshape(n_points, -1)
        values = np.exp(-0.5 * r2.reshape(n_points, -1)[keep])
        cols = flat.reshape(n_points, -1)[keep]
        del flat, r2, valid
        indptr = np.zeros(n_points + 1, dtype=np.int64)
        np.cumsum(keep.sum(axis=1), out=indptr[1:])
        psi = sp.csr_matrix((values, cols, indptr), shape=(n_points, self.size))
        psi.eliminate_zeros()  # exp underflow far out (a cutoff beyond ~38 sigma)
        if any(2 * self._half[i] + 1 > self.shape[i] for i in self.periodic):
            psi.sum_duplicates()  # the stencil wraps onto itself on a short periodic axis
        return psi

    def __call__(self, x) -> np.ndarray:
        """Dense basis matrix, shape ``(N, P)`` (for few points)."""
        return self.evaluate(x).toarray()

    def quadrature_axes(self, points_per_spacing: int = 3) -> tuple[list[np.ndarray], float]:
        """Midpoint-rule axes over the domain and the cell volume.

        ``points_per_spacing`` cells per centre spacing along every coordinate; the nodes
        are the tensor grid of these axes (C order, the last coordinate fastest).

        Returns
        -------
        axes : list of ndarray, one per coordinate, shape (m_i,)
        volume : float
            Common weight of every node.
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
        return axes, volume

    def quadrature(self, points_per_spacing: int = 3) -> tuple[np.ndarray, float]:
        """Midpoint-rule nodes over the domain and their common weight.

        Returns ``nodes`` of shape ``(N_q, n)`` (cell midpoints of a grid with
        ``points_per_spacing`` cells per centre spacing) and the cell volume. For large
        grids use :meth:`quadrature_chunks`, which never holds all nodes.
        """
        axes, volume = self.quadrature_axes(points_per_spacing)
        grids = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1), volume

    def quadrature_chunks(self, points_per_spacing: int = 3, chunk_size: int | None = None):
        """Yield ``(start, nodes)`` blocks of :meth:`quadrature`'s nodes, in its order.

        ``nodes`` has shape ``(m, n)`` with ``m <= chunk_size`` (default
        :meth:`default_chunk_size`) and equals ``quadrature(...)[0][start:start + m]``;
        the weight is ``quadrature_axes(...)[1]``. Memory: one block at a time.
        """
        axes, _ = self.quadrature_axes(points_per_spacing)
        chunk = self.default_chunk_size() if chunk_size is None else int(chunk_size)
        if chunk < 1:
            raise InputError(f"chunk_size {chunk_size!r}; expected an int >= 1")
        sizes = tuple(a.size for a in axes)
        total = int(np.prod(sizes))
        for lo in range(0, total, chunk):
            flat = np.arange(lo, min(lo + chunk, total))
            index = np.unravel_index(flat, sizes)
            yield lo, np.stack([axes[i][index[i]] for i in range(self.dim)], axis=1)
