"""Reference planners run beside a plan (:data:`BASELINES`), inline or in their own process.

``fast_marching`` (the default: the continuous optimum of ``∫ b ds`` on the map pooled to
``baseline_cells`` a side), ``grid_optimum`` (the exact optimum over 8-connected paths of
the full grid, scikit-image) and ``none``. :class:`BaselineSearch` runs one in a forked
process beside the learning on large maps.
"""

from __future__ import annotations

import dataclasses
import multiprocessing

from pfnav.baselines.fast_marching import fast_marching_shape, pooled_fast_marching
from pfnav.baselines.grid_planners import PlannedPath, grid_optimum
from pfnav.errors import InfeasibleProblemError
from pfnav.profiling import stage


class PlanBaseline:
    """A reference planner that ``pfnav plan`` runs beside its plan (:data:`BASELINES`).

    ``name`` is its ``--baseline`` value, ``label`` its name in messages and plots;
    ``costly``: worth a process of its own beside the learning on a large map.
    :meth:`check` refuses a task it cannot do (:class:`InputError`) before any learning;
    :meth:`search` returns its :class:`pfnav.baselines.grid_planners.PlannedPath` (or None: no path).
    """

    name = ""
    label = ""
    costly = True

    def __init__(self, settings):
        self.s = settings

    def check(self, shape, extent, goal_radius: float) -> None:
        """Nothing to check by default."""

    def search(self, values, extent, start, goal, goal_radius, blocked) -> PlannedPath | None:
        raise NotImplementedError


class GridOptimumBaseline(PlanBaseline):
    """The exact minimum of ``∫ b ds`` over 8-connected paths of the map's cells
    (:func:`pfnav.baselines.grid_planners.grid_optimum`, scikit-image ``MCP_Geometric``): about 17-27 CPU s
    and 1.3 GB at 4000 x 4000."""

    name = "grid_optimum"
    label = "grid optimum"

    def search(self, values, extent, start, goal, goal_radius, blocked) -> PlannedPath:
        return grid_optimum(values, extent, start, goal, goal_radius, blocked=blocked)


class FastMarchingBaseline(PlanBaseline):
    """The continuous optimum of ``∫ b ds`` by fast marching on the map pooled to at most
    ``settings.baseline_cells`` cells a side (:func:`pfnav.baselines.fast_marching.pooled_fast_marching`):
    about 1 CPU s at 4000 x 4000 (1000 cells a side), and a lower cost than the grid
    optimum's, which the 8 grid directions lengthen."""

    name = "fast_marching"
    label = "fast marching"

    def check(self, shape, extent, goal_radius: float) -> None:
        """Fast marching needs the goal disc resolved (:func:`fast_marching_shape`)."""
        fast_marching_shape(shape, extent, goal_radius, int(self.s.baseline_cells))

    def search(self, values, extent, start, goal, goal_radius, blocked) -> PlannedPath:
        return pooled_fast_marching(
            values,
            extent,
            start,
            goal,
            goal_radius,
            blocked=blocked,
            max_side=int(self.s.baseline_cells),
        )


class NoBaseline(PlanBaseline):
    """No reference path (``--baseline none``): the plan alone."""

    name = "none"
    label = "none"
    costly = False

    def search(self, values, extent, start, goal, goal_radius, blocked) -> None:
        return None


#: ``--baseline`` name -> the reference planner ``pfnav plan`` runs beside its plan
BASELINES = {b.name: b for b in (FastMarchingBaseline, GridOptimumBaseline, NoBaseline)}


def measured_baseline(reference, values, extent, start, goal, goal_radius, blocked):
    """``reference.search(...)`` (a :data:`BASELINES` planner) and its :class:`StageRecord`
    (``"baseline"``)."""
    with stage("baseline") as meter:
        path = reference.search(values, extent, start, goal, goal_radius, blocked)
    return path, meter.record


class BaselineSearch:
    """The baseline search of a plan (any planner of :data:`BASELINES`), inline or in a
    separate process.

    ``background=False``: searched now, in this process. ``background=True``: searched in a
    forked child process (scikit-image's search holds the GIL, so a thread would not run
    beside the learning), which reads the map from the parent's memory (copy-on-write, no
    pickling of the map) and sends back the path and its :class:`StageRecord` (the
    child's own seconds, CPU seconds and peak memory). :meth:`result` waits for it;
    :meth:`close` ends a child that is still running (a plan that failed meanwhile).
    Where ``fork`` is not available the search runs inline (same result, no overlap).
    """

    def __init__(
        self, reference, values, extent, start, goal, goal_radius, blocked, background: bool
    ):
        args = (reference, values, extent, start, goal, goal_radius, blocked)
        self._proc = self._conn = self._value = None
        if not background or "fork" not in multiprocessing.get_all_start_methods():
            self._value = measured_baseline(*args)
            return
        ctx = multiprocessing.get_context("fork")
        self._conn, child_end = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_baseline_child, args=(child_end, args), daemon=True)
        self._proc.start()
        child_end.close()

    def result(self):
        """``(PlannedPath or None, StageRecord)``; re-raises the search's :class:`InputError`."""
        if self._value is None:
            try:
                kind, value = self._conn.recv()
            except EOFError:
                code = self._proc.exitcode
                raise InfeasibleProblemError(
                    f"the baseline search process ended without a result (exit code "
                    f"{code}); expected a path",
                    "baseline failed",
                ) from None
            self._proc.join()
            if kind == "error":
                raise value
            path, record = value
            # the child's memory is its own (peak_rss_mb is its high-water mark): a name of
            # its own, so that a run's peak adds it rather than taking the larger one
            self._value = (path, dataclasses.replace(record, name=BASELINE_PROCESS_STAGE))
        return self._value

    def close(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            self._proc.terminate()
            self._proc.join()
        if self._conn is not None:
            self._conn.close()


#: the stage of a baseline searched in its own process (its peak memory is that process's)
BASELINE_PROCESS_STAGE = "baseline_process"


def _baseline_child(conn, args) -> None:
    try:
        conn.send(("ok", measured_baseline(*args)))
    except Exception as exc:  # re-raised in the parent by BaselineSearch.result
        conn.send(("error", exc))
    finally:
        conn.close()
