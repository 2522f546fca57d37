"""What the gamma row charges: traversability per unit time (the paper's) or per unit
distance (``program.traversability_per``).

``time`` (default, the paper's): the row is ``d2 v <= gamma``, the expected ``E[∫ b dt]``.

``distance``: the row is ``E[∫ b ds] / v_ref + time_weight E[∫ b dt] <= gamma``. For the
Dubins car ``ds = |u_1| dt`` (the speed control moves the position at unit speed per unit
of ``u_1``; the yaw rate does not move it), so with ``w = u v`` per centre the row is

    time_weight d2 v + sum_{b of control 1} (d2 / v_ref) w_b <= gamma

linear in ``v`` and the speed blocks' fluxes, on every solve path (the conic program, its
cvxpy reference, policy iteration's running cost ``lambda b |u_1| / v_ref`` per unit time).
``v_ref`` (``reference_speed``, default the speed's ``control_bound``) keeps the units of
the time row: at full speed the two rows agree (``time_weight = 0``). ``time_weight > 0``
keeps a small charge on time, so that turning on the spot, which moves no distance, is not
free (a cycle of zero cost is no proper policy of the MDP). This is the metric of a
sampling planner that charges ``∫ b ds`` only (OMPL's ``pfnav.experiments.dubins_planners``).

A vehicle whose path length is not linear in its rates (the planar single integrator:
``|u|_2``) is refused by name.
"""

from __future__ import annotations

import numpy as np

from pfnav.errors import InputError

#: the options of ``program.traversability_per``
TRAVERSABILITY_PER = ("time", "distance")
#: the default charge per unit time beside the charge per distance (``time_weight``)
TIME_WEIGHT = 0.05
#: a control moves the position when its learned planar speed exceeds this fraction of the
#: largest control's (the car's yaw rate: 0 to round-off)
MOVES_POSITION_RTOL = 1e-6


def check_traversability_per(per: str, reference_speed, time_weight) -> None:
    """Raise :class:`InputError` on a bad ``traversability_per``, ``reference_speed`` or
    ``time_weight``."""
    if per not in TRAVERSABILITY_PER:
        raise InputError(f"traversability_per={per!r}; expected one of {TRAVERSABILITY_PER}")
    if per == "time" and (reference_speed is not None or time_weight != TIME_WEIGHT):
        raise InputError(
            "reference_speed and time_weight set with traversability_per='time'; expected "
            "them only with traversability_per='distance'"
        )
    if reference_speed is not None and not (np.isfinite(reference_speed) and reference_speed > 0):
        raise InputError(
            f"reference_speed={reference_speed!r}; expected a positive finite speed or None"
        )
    if not (np.isfinite(time_weight) and time_weight >= 0):
        raise InputError(f"time_weight={time_weight!r}; expected a finite number >= 0")


def speed_control(velocities: np.ndarray) -> int:
    """The one control that moves the planar position (the car's speed ``u_1``).

    ``velocities`` ``(m + 1, P, n)``: the model's learned drift and per-control velocities
    at the centres (:class:`pfnav.learning.flow_terms.OperatorModel`). Raises
    :class:`InputError` unless the drift does not move the position and exactly one
    control does. The charge is per unit of that control (``ds = |u_1| dt``, the car's
    dynamics), not per unit of the learned speed (0.97-0.99 on Example 2's chain: the
    velocities are averages over a neighbourhood of headings).
    """
    planar = np.linalg.norm(np.asarray(velocities, dtype=float)[..., :2], axis=2)  # (m+1, P)
    top = float(np.nanmax(planar))
    moves = np.nanmax(planar, axis=1) > MOVES_POSITION_RTOL * top
    controls = np.flatnonzero(moves[1:])
    if moves[0] or controls.size != 1:
        raise InputError(
            "traversability_per='distance' needs a car: one control (the speed) that moves "
            f"the position and a drift that does not; the model's drift moves it: "
            f"{bool(moves[0])}, controls that move it: {controls.tolist()} (a path length "
            "that is not linear in the rates, e.g. the single integrator's |u|_2); expected "
            "traversability_per='time'"
        )
    j = int(controls[0])
    return j


def gamma_row(
    settings: tuple,
    d2: np.ndarray,
    active_mask: np.ndarray,
    blocks,
    velocities: np.ndarray,
    control_bound,
) -> tuple[np.ndarray, np.ndarray | None, float | None]:
    """The gamma row's charge per unit of ``v`` and per unit of each block's flux.

    Parameters
    ----------
    settings : tuple             ``(traversability_per, reference_speed, time_weight)``:
        ``time`` or ``distance`` (module docstring), ``v_ref`` (None: the speed's
        ``control_bound``), the charge per unit time beside the distance's
    d2 : ndarray (n_free,)       the weights of ``b`` (``E[∫ b dt] = d2 v``)
    active_mask : ndarray (n_free,) of bool
    blocks : sequence of :class:`pfnav.learning.flow_terms.FluxBlock`
    velocities : ndarray (m + 1, P, n)
    control_bound : ndarray (m,) or None

    Returns
    -------
    d2_row : ndarray (n_free,)         ``d2`` (time) or ``time_weight d2`` (distance)
    flux_row : ndarray (n_blocks, n_active) or None   ``d2 / v_ref`` on the speed blocks
    reference_speed : float or None    ``v_ref`` used (None for time)
    """
    per, reference_speed, time_weight = settings
    if per == "time":
        return d2, None, None
    j = speed_control(velocities)
    if any(bl.control == j and bl.sign == 0 for bl in blocks):
        raise InputError(
            "traversability_per='distance' charges |u_1| v = w_1+ + w_1-, linear only in a "
            "chain's one-signed flux blocks; the model has a signed (Galerkin) speed flux; "
            "expected operators.method 'upwind' (the chain) or traversability_per='time'"
        )
    if reference_speed is None:
        bound = np.inf if control_bound is None else float(np.asarray(control_bound)[j])
        if not np.isfinite(bound):
            raise InputError(
                "traversability_per='distance' without reference_speed needs a finite "
                f"control_bound on the speed (control {j}); expected reference_speed or "
                "control_bound"
            )
        reference_speed = bound
    d2_active = np.asarray(d2, dtype=float)[active_mask]
    flux_row = np.zeros((len(blocks), d2_active.size))
    for b, bl in enumerate(blocks):
        if bl.control == j:
            flux_row[b] = d2_active / float(reference_speed)
    return float(time_weight) * np.asarray(d2, dtype=float), flux_row, float(reference_speed)


def row_value(problem, v_free: np.ndarray, fluxes) -> float:
    """The gamma row's left-hand side at ``v`` (``(n_free,)``) and the block fluxes (one
    ``(n_active,)`` array per block): ``d2 v`` plus the flux charges (``distance``)."""
    out = float(problem.d2 @ v_free)
    if problem.d2_flux is not None:
        out += float(sum(row @ w for row, w in zip(problem.d2_flux, fluxes, strict=True)))
    return out


def row_settings(problem) -> dict:
    """What the gamma row charges, for the records (``solution.json``):
    ``traversability_per`` and, per distance, ``reference_speed`` and ``time_weight``."""
    if problem.traversability_per == "time":
        return {"traversability_per": "time"}
    return {
        "traversability_per": problem.traversability_per,
        "reference_speed": problem.reference_speed,
        "time_weight": problem.time_weight,
    }


def simulated_row(settings: dict, int_b_dt: np.ndarray, int_b_ds: np.ndarray) -> np.ndarray:
    """The gamma row's quantity of closed-loop trajectories, ``(N,)``: ``∫ b dt`` (time) or
    ``∫ b ds / v_ref + time_weight ∫ b dt`` (distance), from each trajectory's integrals
    ``int_b_dt``, ``int_b_ds`` ``(N,)`` (:func:`pfnav.control.simulate.trajectory_metrics`),
    so that it compares with the program's prediction (``settings``:
    :func:`row_settings`)."""
    per = settings.get("traversability_per", "time")
    dt = np.asarray(int_b_dt, dtype=float)
    if per == "time":
        return dt
    if per != "distance":
        raise InputError(f"traversability_per={per!r}; expected one of {TRAVERSABILITY_PER}")
    ds = np.asarray(int_b_ds, dtype=float)
    return ds / float(settings["reference_speed"]) + float(settings["time_weight"]) * dt
