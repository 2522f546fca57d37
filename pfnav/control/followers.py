"""A pure-pursuit path follower: the baseline that tracks one planned path.

:class:`PurePursuit` is a feedback ``u = k(x)`` with the call interface of
:class:`pfnav.control.feedback.DensityFeedback` (states ``(N, n)`` in, controls ``(N, m)`` out), so
:func:`pfnav.control.simulate.simulate` runs it unchanged. It is stateless: at every call the
follower finds the nearest point of the nearest path (paths resampled every ``resolution``
metres) and aims at the point ``lookahead`` metres further along that path (the path's
end once within ``lookahead`` of it).

* single integrator (``n = 2``): ``u = speed * e``, ``e`` the unit vector to the aim point;
* Dubins car (``x, y, heading``): with ``alpha`` the angle from the heading to the aim
  point, the pure-pursuit curvature ``kappa = 2 sin(alpha) / l`` (``l`` the distance to the
  aim point), ``u1 = speed * max(cos alpha, min_speed_fraction)`` (slow down while
  turning towards a point behind) and ``u2 = u1 kappa``, or the full turn rate towards the
  full turn rate ``turn_bound`` towards the aim point when ``|alpha| > pi / 2``; ``u2`` is clipped to ``+-turn_bound``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from pfnav.errors import InputError
from pfnav.world.sets import as_points


def resample_path(path, resolution: float) -> np.ndarray:
    """Points every ``resolution`` metres along a polyline ``(K, 2)`` (end point kept)."""
    path = as_points(path, 2, "path")
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    if arc[-1] <= 0:
        raise InputError("path has zero length; expected at least two distinct points")
    s = np.append(np.arange(0.0, arc[-1], resolution), arc[-1])
    return np.column_stack([np.interp(s, arc, path[:, i]) for i in range(2)])


class PurePursuit:
    """Pure-pursuit follower of one or more planned paths (module docstring).

    Parameters
    ----------
    paths : sequence of array (K, 2)
        Polylines in metres, each from a start region to the target.
    lookahead : float
        Aim-point distance along the path, metres.
    speed : float
        Commanded speed, m/s (single integrator: the Euclidean speed; Dubins: ``u1``).
    turn_bound : float, optional
        ``|u2| <= turn_bound`` (Dubins only).
    min_speed_fraction : float
        Dubins: ``u1 >= min_speed_fraction * speed`` while turning.
    resolution : float
        Path resampling step, metres.
    """

    def __init__(
        self,
        paths: Sequence,
        lookahead: float,
        speed: float,
        turn_bound: float | None = None,
        min_speed_fraction: float = 0.2,
        resolution: float = 0.02,
    ):
        for name, val in (("lookahead", lookahead), ("speed", speed), ("resolution", resolution)):
            if not (np.isfinite(val) and val > 0):
                raise InputError(f"{name}={val!r}; expected a positive number")
        if not 0 <= min_speed_fraction <= 1:
            raise InputError(f"min_speed_fraction={min_speed_fraction!r}; expected 0..1")
        if not len(paths):
            raise InputError("no paths; expected at least one planned path")
        pts, arcs = [], []
        for path in paths:
            p = resample_path(path, resolution)
            pts.append(p)
            arcs.append(
                np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
            )
        self.paths = tuple(pts)
        self.lookahead = float(lookahead)
        self.speed = float(speed)
        self.turn_bound = None if turn_bound is None else float(turn_bound)
        self.min_speed_fraction = float(min_speed_fraction)
        self._points = np.vstack(pts)
        self._path_id = np.concatenate([np.full(len(p), i) for i, p in enumerate(pts)])
        self._arc = np.concatenate(arcs)
        self._offset = np.concatenate([[0], np.cumsum([len(p) for p in pts])])[:-1]
        self._length = np.array([a[-1] for a in arcs])
        # nearest path point by a k-d tree: the brute-force distance matrix (N x every
        # resampled point, ~5e4 for one path per start) was most of a closed loop's time
        self._tree = cKDTree(self._points)

    def aim_points(self, pos: np.ndarray) -> np.ndarray:
        """Aim point for every position ``(N, 2)``, shape ``(N, 2)``."""
        near = self._tree.query(pos)[1]
        pid = self._path_id[near]
        s_aim = np.minimum(self._arc[near] + self.lookahead, self._length[pid])
        out = np.empty_like(pos)
        for i in np.unique(pid):
            sel = pid == i
            p = self.paths[i]
            arc = self._arc[self._offset[i] : self._offset[i] + len(p)]
            out[sel] = np.column_stack([np.interp(s_aim[sel], arc, p[:, c]) for c in range(2)])
        return out

    def __call__(self, x) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if x.shape[1] not in (2, 3):
            raise InputError(f"states have shape {x.shape}; expected (N, 2) or (N, 3)")
        pos = x[:, :2]
        diff = self.aim_points(pos) - pos
        dist = np.linalg.norm(diff, axis=1)
        if x.shape[1] == 2:
            with np.errstate(invalid="ignore", divide="ignore"):
                e = np.where(dist[:, None] > 1e-12, diff / dist[:, None], 0.0)
            return self.speed * e
        alpha = np.arctan2(diff[:, 1], diff[:, 0]) - x[:, 2]
        alpha = (alpha + np.pi) % (2 * np.pi) - np.pi
        u1 = self.speed * np.maximum(np.cos(alpha), self.min_speed_fraction)
        with np.errstate(invalid="ignore", divide="ignore"):
            kappa = np.where(dist > 1e-12, 2 * np.sin(alpha) / dist, 0.0)
        u2 = u1 * kappa
        # a point behind: turn towards it as fast as allowed (without a bound: at the
        # tightest pure-pursuit curvature, sin alpha = +-1)
        behind = np.abs(alpha) > np.pi / 2
        if self.turn_bound is None:
            with np.errstate(invalid="ignore", divide="ignore"):
                u2 = np.where(behind & (dist > 1e-12), np.sign(alpha) * 2 * u1 / dist, u2)
        else:
            u2 = np.where(behind, np.sign(alpha) * self.turn_bound, u2)
        bound = np.inf if self.turn_bound is None else self.turn_bound
        return np.column_stack([u1, np.clip(u2, -bound, bound)])
