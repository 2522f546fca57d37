"""Vectorised closed-loop simulation of many trajectories with per-trajectory metrics.

All trajectories advance together with classical RK4 on ``xdot = f(x) + g(x) k(x)``
(the feedback is evaluated at every stage). With process noise ``s(x)`` (``simulation.noise``:
a constant or a :class:`pfnav.world.noise.NoiseModel`) the state follows
``dx = (f + g k) dt + s(x) dW`` (Ito) by Euler-Maruyama on top of the deterministic step:
``x_{k+1} = RK4(x_k) + s(x_k) sqrt(dt) xi_k``, the intensity taken at the step's start, so
one step's variance is ``s(x_k)^2 dt`` and the noise adds no drift. The draws ``xi_k`` of shape ``(N, n)`` come
from one generator seeded by ``noise_seed`` and are drawn for every trajectory at every
step (used or not), so trajectory ``i`` sees the same noise under any feedback law. A trajectory stops when it enters the target,
leaves the domain, or reaches ``t_max``; entering an obstacle is recorded, not stopped,
so that a collision shows up in the metrics.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from pfnav.errors import InputError
from pfnav.world.dynamics import ControlAffine
from pfnav.world.noise import as_noise_model
from pfnav.world.sets import Box, Disc, as_points


@dataclass(frozen=True)
class ClosedLoopResult:
    """Trajectories and metrics.

    Attributes
    ----------
    t : ndarray (K,)
    states : ndarray (N, K, n)     NaN after a trajectory stopped
    controls : ndarray (N, K, m)   control applied at each sample (NaN after the stop)
    metrics : pandas.DataFrame     one row per trajectory: ``reached``, ``collided``,
        ``left_domain``, ``time``, ``path_length``, ``int_b_dt``, ``int_b_ds``,
        ``energy`` (int |u|^2 dt), ``max_abs_u``, ``max_curvature`` (Dubins: max |u2/u1|)
    seconds : float
    """

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    metrics: pd.DataFrame
    seconds: float

    def summary(self) -> dict:
        m = self.metrics
        return {
            "n_trajectories": int(len(m)),
            "n_reached": int(m["reached"].sum()),
            "n_collided": int(m["collided"].sum()),
            "n_left_domain": int(m["left_domain"].sum()),
            "max_abs_u": float(m["max_abs_u"].max()),
            "traversability_simulated": float(m["int_b_dt"].mean()),
            "traversability_simulated_sem": float(m["int_b_dt"].std(ddof=1) / np.sqrt(len(m)))
            if len(m) > 1
            else 0.0,
            "mean_time": float(m["time"].mean()),
            "mean_path_length": float(m["path_length"].mean()),
            "mean_int_b_ds": float(m["int_b_ds"].mean()),
            "mean_energy": float(m["energy"].mean()),
        }


def check_starts(x0, domain: Box, obstacles: Sequence[Disc]) -> np.ndarray:
    """Starts as ``(N, n)``; raise if one is outside the domain or inside an obstacle."""
    x0 = domain.check_inside(x0, "start")
    for obs in obstacles:
        inside = obs.contains(x0)
        if np.any(inside):
            bad = x0[inside][0]
            raise InputError(
                f"start {np.round(bad, 6).tolist()} lies inside the obstacle centred at "
                f"{obs.centre.tolist()} with radius {obs.radius:g}; expected a free start"
            )
    return x0


def simulate(
    dynamics: ControlAffine,
    feedback: Callable[[np.ndarray], np.ndarray],
    x0,
    *,
    domain: Box,
    target: Disc,
    obstacles: Sequence[Disc] = (),
    traversability: Callable[[np.ndarray], np.ndarray],
    dt: float = 0.01,
    t_max: float = 30.0,
    progress: bool = False,
    noise=None,
    noise_seed: int | None = None,
) -> ClosedLoopResult:
    """Integrate the closed loop from every start in ``x0`` (shape ``(N, n)``).

    ``noise``: process noise ``s``, a number or one per coordinate (state units per
    sqrt(second)), or a :class:`pfnav.world.noise.NoiseModel` ``s(x)``; None or 0 is the
    deterministic loop. Noise needs ``noise_seed``.
    """
    if not (dt > 0 and t_max > dt):
        raise InputError(f"dt={dt!r}, t_max={t_max!r}; expected 0 < dt < t_max")
    x0 = check_starts(as_points(x0, dynamics.state_dim, "start"), domain, obstacles)
    noise_model = as_noise_model(noise, dynamics.state_dim, "simulation noise")
    rng = None
    if not noise_model.is_zero:
        if noise_seed is None or int(noise_seed) != noise_seed:
            raise InputError(
                f"noise={noise!r} with noise_seed={noise_seed!r}; expected an integer seed "
                "for the noise draws"
            )
        rng = np.random.default_rng(int(noise_seed))
    t_start = time.perf_counter()
    n, nx, nu = x0.shape[0], dynamics.state_dim, dynamics.control_dim
    n_steps = int(np.ceil(t_max / dt))
    states = np.full((n, n_steps + 1, nx), np.nan)
    controls = np.full((n, n_steps + 1, nu), np.nan)
    states[:, 0] = x0
    alive = ~target.contains(x0)
    reached = ~alive
    left = np.zeros(n, dtype=bool)
    stop_step = np.zeros(n, dtype=int)

    def closed_loop(x):
        return dynamics.vector_field(x, feedback(x))

    x = x0.copy()
    bar = tqdm(total=n_steps, desc="closed loop", disable=not progress, leave=False)
    for k in range(n_steps):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        xi = rng.standard_normal((n, nx))[idx] if rng is not None else None
        xa = x[idx]
        ua = feedback(xa)
        controls[idx, k] = ua
        k1 = dynamics.vector_field(xa, ua)
        k2 = closed_loop(xa + 0.5 * dt * k1)
        k3 = closed_loop(xa + 0.5 * dt * k2)
        k4 = closed_loop(xa + dt * k3)
        xn = xa + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if xi is not None:
            xn = xn + noise_model(xa) * np.sqrt(dt) * xi  # Ito: s at the step's start
        xn = domain.wrap(xn)
        x[idx] = xn
        states[idx, k + 1] = xn
        stop_step[idx] = k + 1
        hit = target.contains(xn)
        out = ~domain.contains(xn)
        reached[idx[hit]] = True
        left[idx[out & ~hit]] = True
        alive[idx[hit | out]] = False
        bar.update(1)
    bar.close()
    t = dt * np.arange(n_steps + 1)
    metrics = trajectory_metrics(
        dynamics, states, controls, stop_step, dt, traversability, obstacles
    )
    metrics.insert(0, "reached", reached)
    metrics.insert(2, "left_domain", left)
    return ClosedLoopResult(t, states, controls, metrics, time.perf_counter() - t_start)


def trajectory_metrics(dynamics, states, controls, stop_step, dt, traversability, obstacles):
    """Per-trajectory integrals by the trapezoid rule over the samples before the stop."""
    rows = []
    curvature = getattr(dynamics, "curvature", None)
    for i in range(states.shape[0]):
        k = stop_step[i]
        xs = states[i, : k + 1]
        us = controls[i, :k]
        pos = xs[:, :2]
        ds = np.linalg.norm(np.diff(pos, axis=0), axis=1)
        b = traversability(xs)
        b_mid = 0.5 * (b[1:] + b[:-1])
        collided = False
        for obs in obstacles:
            collided |= bool(np.any(obs.contains(xs)))
        rows.append(
            {
                "collided": collided,
                "time": k * dt,
                "path_length": float(ds.sum()),
                "int_b_dt": float(b_mid.sum() * dt),
                "int_b_ds": float((b_mid * ds).sum()),
                "energy": float((us**2).sum() * dt),
                "max_abs_u": float(np.abs(us).max()) if k > 0 else 0.0,
                "max_curvature": float(curvature(us).max()) if (curvature and k > 0) else np.nan,
            }
        )
    return pd.DataFrame(rows)
