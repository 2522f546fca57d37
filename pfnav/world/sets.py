"""Sets of the navigation problem: the state box and discs in the position plane.

Array layout (the same everywhere in pfnav): a batch of points is an array of shape
``(N, n)``, one point per row; a single point may be given as shape ``(n,)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from pfnav.errors import InputError


def as_points(x, n: int, name: str = "x") -> np.ndarray:
    """Return ``x`` as a float array of shape ``(N, n)``, with a clear error otherwise."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n:
        raise InputError(f"{name} has shape {np.shape(x)}; expected (N, {n}) or ({n},)")
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.all(np.isfinite(arr), axis=1)][0]
        raise InputError(
            f"{name} contains a non-finite point {bad.tolist()}; expected finite values"
        )
    return arr


@dataclass(frozen=True)
class Box:
    """Axis-aligned box ``{x : lower <= x <= upper}`` in the full state space.

    Parameters
    ----------
    lower, upper : array_like, shape (n,)
    periodic : tuple of int
        State coordinates that are angles; ``lower``/``upper`` of such a coordinate
        must span one period (e.g. ``[-pi, pi)``).
    """

    lower: np.ndarray
    upper: np.ndarray
    periodic: tuple[int, ...] = field(default=())

    def __post_init__(self):
        lower = np.asarray(self.lower, dtype=float).ravel()
        upper = np.asarray(self.upper, dtype=float).ravel()
        if lower.shape != upper.shape or not np.all(upper > lower):
            raise InputError(
                f"box bounds lower={lower.tolist()} upper={upper.tolist()}; expected upper > lower"
            )
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "periodic", tuple(int(i) for i in self.periodic))

    @property
    def dim(self) -> int:
        return self.lower.size

    @property
    def widths(self) -> np.ndarray:
        return self.upper - self.lower

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """Map periodic coordinates of ``x`` (shape ``(N, n)``) into ``[lower, upper)``."""
        if not self.periodic:
            return x
        x = np.array(x, dtype=float, copy=True)
        for i in self.periodic:
            x[..., i] = self.lower[i] + np.mod(x[..., i] - self.lower[i], self.widths[i])
        return x

    def contains(self, x) -> np.ndarray:
        """Boolean mask, shape ``(N,)``; periodic coordinates always count as inside."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        inside = np.ones(x.shape[0], dtype=bool)
        for i in range(self.dim):
            if i in self.periodic:
                continue
            inside &= (x[:, i] >= self.lower[i]) & (x[:, i] <= self.upper[i])
        return inside

    def sample(self, n_samples: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform samples, shape ``(n_samples, n)``."""
        return self.lower + rng.random((n_samples, self.dim)) * self.widths

    def check_inside(self, x, name: str = "point") -> np.ndarray:
        x = as_points(x, self.dim, name)
        outside = ~self.contains(x)
        if np.any(outside):
            bad = x[outside][0]
            raise InputError(
                f"{name} {np.round(bad, 6).tolist()} lies outside the domain "
                f"[{', '.join(f'{lo:g}..{hi:g}' for lo, hi in zip(self.lower, self.upper, strict=True))}]"
            )
        return x


@dataclass(frozen=True)
class Disc:
    """Closed disc (ball) in the position coordinates ``dims`` of the state.

    ``Disc((0, 2), 1.0)`` is ``{x : |x[:2] - (0, 2)| <= 1}`` for any state dimension.
    """

    centre: np.ndarray
    radius: float
    dims: tuple[int, ...] = (0, 1)

    def __post_init__(self):
        centre = np.asarray(self.centre, dtype=float).ravel()
        if centre.size != len(self.dims):
            raise InputError(
                f"disc centre {centre.tolist()} has {centre.size} coordinates; "
                f"expected {len(self.dims)} (dims={self.dims})"
            )
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise InputError(f"disc radius {self.radius!r}; expected a positive finite number")
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "radius", float(self.radius))
        object.__setattr__(self, "dims", tuple(int(d) for d in self.dims))

    def distance_to_centre(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return np.linalg.norm(x[:, list(self.dims)] - self.centre, axis=1)

    def towards(self, x) -> np.ndarray:
        """Unit vectors from the points ``x`` to the disc's centre, in its ``dims``,
        shape ``(N, len(dims))`` (the direction of approach)."""
        diff = self.centre - np.atleast_2d(x)[:, list(self.dims)]
        return diff / np.maximum(np.linalg.norm(diff, axis=1, keepdims=True), 1e-300)

    def signed_distance(self, x) -> np.ndarray:
        """Distance to the disc's boundary, negative inside; shape ``(N,)``."""
        return self.distance_to_centre(x) - self.radius

    def contains(self, x, margin: float = 0.0) -> np.ndarray:
        """Mask of points within ``radius + margin`` of the centre, shape ``(N,)``."""
        return self.distance_to_centre(x) <= self.radius + margin

    def sample(self, n_samples: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform samples in the disc, shape ``(n_samples, len(dims))``."""
        k = len(self.dims)
        direction = rng.standard_normal((n_samples, k))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        r = self.radius * rng.random(n_samples) ** (1.0 / k)
        return self.centre + direction * r[:, None]

    @classmethod
    def from_config(cls, spec) -> Disc:
        """Build from ``{"centre": [...], "radius": r}`` (the config's form)."""
        return cls(spec["centre"], spec["radius"], tuple(spec.get("dims", (0, 1))))


def initial_density(sets: Sequence[Disc]) -> Callable[[np.ndarray], np.ndarray]:
    """Indicator of the union of ``sets`` (uniform over it; normalised on ``X1``)."""

    def h0(x):
        x = np.atleast_2d(x)
        inside = np.zeros(x.shape[0], dtype=bool)
        for s in sets:
            inside |= s.contains(x)
        return inside.astype(float)

    return h0


def sample_initial(sets: Sequence[Disc], domain: Box, n_samples: int, seed: int) -> np.ndarray:
    """Samples of ``h0``: uniform on the union of ``sets`` within the domain, ``(N, n)``.

    Coordinates the discs do not constrain (the Dubins heading) are uniform over the
    domain. Rejection sampling over the union's bounding box keeps it exactly uniform
    where discs overlap or stick out of the domain (the paper's X01 does).
    """
    rng = np.random.default_rng(seed)
    lo, hi = domain.lower.copy(), domain.upper.copy()
    for i in sets[0].dims:
        lo[i] = max(lo[i], min(s.centre[s.dims.index(i)] - s.radius for s in sets))
        hi[i] = min(hi[i], max(s.centre[s.dims.index(i)] + s.radius for s in sets))
    h0 = initial_density(sets)
    out = np.empty((0, domain.dim))
    while out.shape[0] < n_samples:
        cand = lo + rng.random((4 * n_samples, domain.dim)) * (hi - lo)
        out = np.vstack([out, cand[h0(cand) > 0]])
    return out[:n_samples]
