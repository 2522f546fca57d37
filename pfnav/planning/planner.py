"""The planning core: :class:`Planner` (``fit`` / ``plan``), :func:`plan` for one call, and
:func:`plan_to_goal` (the command line's entry).

One plan, stage by stage (each measured by :class:`pfnav.profiling.StageProfile` and
reported on one progress line):

1. the task (:class:`PlanTask`): the map, start, goal and obstacles, checked;
2. the scene (:class:`PlanScene`): the planning frame (the extent's longer side mapped to
   ``frame_size``, the speed to 1, where the time step and the sampling density are
   tuned), the resolution (:func:`pfnav.planning.resolution.choose_resolution`), the basis,
   the target (the sink inside the goal disc), the obstacles inflated by one spacing, the
   map as the program sees it, and the grid-graph reachability check (before any
   learning);
3. the model: snapshots of the vehicle and the operators (:class:`PlanMethod`), learnt once
   per basis and reused by every later plan on it (they depend on the vehicle, the basis
   and the data, not on the map, the goal or the start);
4. the program and its solve under the budget (:mod:`pfnav.program.budget`), by policy iteration
   where the program is an MDP and by Clarabel otherwise;
5. the feedback (:func:`pfnav.control.feedback.feedback_for`: the value look-ahead where the solve
   gives a value function) and the closed loop from the start;
6. the baseline (:mod:`pfnav.planning.baselines`), beside the learning on large maps.

Frame. The plan works in any length unit: positions come back in the file's units, times
in seconds for a vehicle with ``|u_j| <= speed`` (file units per second), ``gamma`` and
``∫ b dt`` in b x seconds. Every path is scored by one metric: ``∫ b ds`` of the bilinear
map along the path (:func:`pfnav.baselines.path_metrics.line_integral`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from pfnav.baselines.grid_planners import check_reachable
from pfnav.baselines.path_metrics import line_integral
from pfnav.control.feedback import FeedbackData, feedback_for
from pfnav.control.simulate import simulate
from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.learning.basis import GaussianRBFGrid
from pfnav.maps.grids import MaskObstacle, check_extent, obstacle_cells
from pfnav.planning.baselines import BASELINES, BaselineSearch, FastMarchingBaseline
from pfnav.planning.methods import PlanMethod, frame_noise
from pfnav.planning.model_file import PlanModel, model_settings
from pfnav.planning.progress import describe_baseline, log_stderr, stage_text
from pfnav.planning.refinement import CorridorWall, corridor_snapshots, path_corridor
from pfnav.planning.resolution import basis_shape, choose_resolution
from pfnav.planning.results import PlanContext, PlanningFrame, TerrainPlan
from pfnav.planning.settings import PlanSettings
from pfnav.planning.task import PlanScene, PlanTask, model_key
from pfnav.planning.update import PlanState, replan
from pfnav.planning.vehicles import VEHICLES
from pfnav.profiling import StageProfile
from pfnav.world.dynamics import generate_snapshots
from pfnav.world.sets import Disc
from pfnav.world.terrain import (
    GridTraversability,
    ZeroOnTarget,
    cell_averages,
)

#: the corridor's half-width round the reference path, in basis spacings
CORRIDOR_SPACINGS = 6.0


class Planner:
    """Plan on traversability maps with one learned model per basis (scikit-learn style:
    the constructor stores the settings, :meth:`fit` and :meth:`plan` check and use them).

    Parameters
    ----------
    settings : PlanSettings or None
    **overrides
        Fields of :class:`PlanSettings` (``vehicle="dubins"``, ``n_rbf=60``, ...).

    Attributes
    ----------
    models_ : dict
        Learned operator models by :func:`model_key`; a plan on a basis seen before reuses
        its model (no snapshots, no operators).
    model_ : PlanModel or None
        The last model fitted or used (:meth:`save_model` writes it).
    loaded_ : tuple or None
        ``(PlanModel, file)`` after :meth:`load_model`: every plan must use that model.
    """

    def __init__(self, settings: PlanSettings | None = None, **overrides):
        self.settings = dataclasses.replace(settings or PlanSettings(), **overrides)
        self.models_ = {}
        self.model_ = None
        self.loaded_ = None

    # -- stages -------------------------------------------------------------------------------
    def _checked(self) -> PlanSettings:
        s = self.settings
        s.check()
        if s.vehicle not in VEHICLES:
            raise InputError(f"--vehicle {s.vehicle!r}; expected one of {sorted(VEHICLES)}")
        return s

    def _frame(self, extent) -> PlanningFrame:
        """The planning frame of ``extent``: its centre at 0, its longer side ``frame_size``."""
        e = extent
        centre = np.array([0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3])])
        longer = max(e[1] - e[0], e[3] - e[2])
        return PlanningFrame(centre, self.settings.frame_size / longer, float(self.settings.speed))

    def _basis(self, vehicle, frame: PlanningFrame, extent, n_rbf: int) -> GaussianRBFGrid:
        """``n_rbf`` centres along the extent's longer side, in the frame, for ``vehicle``."""
        s = self.settings
        shape = vehicle.shape(basis_shape(extent, int(n_rbf)))
        return GaussianRBFGrid(
            vehicle.domain(frame.extent(extent)), shape, s.sigma_factor, s.cutoff
        )

    def _method(self, vehicle) -> PlanMethod:
        return PlanMethod(
            self.settings.operators or vehicle.default_operators, self.settings, vehicle
        )

    def _resolution(self, task: PlanTask, method: PlanMethod, blocked, profile):
        """``(n_rbf, why, corridor)``."""
        s = self.settings
        if s.n_rbf != "auto":
            return int(s.n_rbf), "given (--rbf)", False
        diagonal = math.hypot(*task.cell) if task.obstacle_mask is not None else 0.0
        with profile.stage("resolution"):
            choice = choose_resolution(
                s, task.extent, task.values.shape, task.start, task.goal, blocked,
                method.method, diagonal, method.via, refine=method.refinable,
            )  # fmt: skip
        return choice.n_rbf, f"auto: {choice.describe()}", choice.corridor

    def scene(self, task: PlanTask, profile: StageProfile, say) -> tuple[PlanScene, PlanMethod]:
        """Stages ``obstacles``, ``resolution``, ``reachability``: the task in the frame."""
        s = self._checked()
        frame = self._frame(task.extent)
        vehicle = VEHICLES[s.vehicle](s, frame)
        vehicle.check(task.start_heading, task.goal_heading)
        method = self._method(vehicle)
        with profile.stage("obstacles"):
            blocked = obstacle_cells(
                task.values.shape, task.extent, task.obstacles, task.obstacle_mask
            )
        n_rbf, why, corridor = self._resolution(task, method, blocked, profile)
        fext = frame.extent(task.extent)
        basis = self._basis(vehicle, frame, task.extent, n_rbf)
        say(f"resolution: {' x '.join(map(str, basis.shape))} RBFs ({why})")
        spacing = float(basis.spacing[:2].max())
        goal_r = s.goal_radius if s.goal_radius is not None else 2.5 * spacing / frame.scale
        start_r = s.start_radius if s.start_radius is not None else spacing / frame.scale
        target = self._target(task, vehicle, frame, basis, goal_r, spacing)
        BASELINES[s.baseline](s).check(task.values.shape, task.extent, goal_r)
        with profile.stage("reachability"):
            check_reachable(
                task.values, task.extent, task.start, task.goal, goal_r, blocked=blocked
            )
        say(
            f"reachability: the goal is connected to the start ({_timing(profile, 'reachability')})"
        )
        f_obstacles = [
            Disc(frame.to_frame(o.centre), o.radius * frame.scale) for o in task.obstacles
        ]
        if task.obstacle_mask is not None:
            f_obstacles.append(MaskObstacle(task.obstacle_mask, fext, task.mask_label))
        b_frame = ZeroOnTarget(GridTraversability(task.values, fext), target, 0.0)
        quad, b_program = self._program_map(task, frame, basis, target, b_frame, spacing)
        scene = PlanScene(
            task, frame, vehicle, basis, why, goal_r, start_r, target,
            -s.sink_margin_spacings * spacing, f_obstacles, blocked, b_frame, b_program, quad,
            corridor,
        )  # fmt: skip
        return scene, method

    def _target(self, task, vehicle, frame, basis, goal_r, spacing):
        s = self.settings
        start, goal = task.start, task.goal
        if np.linalg.norm(start - goal) <= goal_r:
            raise InputError(
                f"start ({start[0]:g}, {start[1]:g}) lies inside the goal disc of radius "
                f"{goal_r:g} around ({goal[0]:g}, {goal[1]:g}); expected a start outside it"
            )
        target = vehicle.target(
            frame.to_frame(goal), goal_r * frame.scale, task.goal_heading, basis
        )
        if not np.any(target.contains(basis.centres, margin=-s.sink_margin_spacings * spacing)):
            raise InputError(
                f"goal radius {goal_r:g} leaves no RBF centre more than "
                f"{s.sink_margin_spacings:g} spacing ({s.sink_margin_spacings * spacing / frame.scale:g}) "
                f"inside the goal disc, so the program has no sink; expected a goal radius of at "
                f"least {(s.sink_margin_spacings + 0.75) * spacing / frame.scale:.3g} or a larger --rbf"
            )
        return target

    def _program_map(self, task, frame, basis, target, b_frame, spacing):
        """Quadrature nodes per spacing and the map as the program sees it."""
        s = self.settings
        cell = min(task.cell)
        quad = s.quadrature_per_spacing or int(
            np.clip(math.ceil(spacing / (cell * frame.scale)), 3, 8)
        )
        if s.vehicle != "point":
            quad = min(quad, 3)  # nodes per spacing per coordinate, heading included
        if s.map_quadrature != "average":
            return quad, b_frame
        # the program sees the map's cell means on its quadrature cells
        q_axes = basis.quadrature_axes(quad)[0][:2]
        coarse = cell_averages(task.values, frame.extent(task.extent), q_axes)
        q_ext = (q_axes[0][0], q_axes[0][-1], q_axes[1][0], q_axes[1][-1])
        return quad, ZeroOnTarget(GridTraversability(coarse, q_ext), target, 0.0)

    def learn(
        self, basis: GaussianRBFGrid, vehicle, method: PlanMethod, profile, say, corridor=None
    ):
        """Stages ``snapshots`` and ``operators``, or the model learnt before on this basis.
        ``corridor`` (a mask of the centres, or None): data only where the corridor's
        estimates need it (:func:`pfnav.planning.refinement.corridor_snapshots`), not kept for
        reuse. Returns ``(model, n_samples)``."""
        s = self.settings
        key = model_key(basis, s, method.method)
        n_samples = int(s.samples_per_rbf) * basis.size
        if key in self.models_ and corridor is None:
            say(f"operators: reused the model learnt on this basis ({method.label()})")
            return self.models_[key], n_samples
        with profile.stage("snapshots"):
            if corridor is None:
                data = generate_snapshots(
                    vehicle.dynamics(), basis.domain, n_samples, s.dt, seed=int(s.seed),
                    sampling="sobol",
                )  # fmt: skip
            else:
                data = corridor_snapshots(
                    vehicle.dynamics(), basis, corridor, int(s.samples_per_rbf), s.dt, int(s.seed)
                )
        n_samples = data.n_samples
        say(f"snapshots: {n_samples} samples ({_timing(profile, 'snapshots')})")
        with profile.stage("operators"):
            model = method.fit(basis, data)
        say(
            f"operators: {' x '.join(map(str, basis.shape))} RBFs, {method.label()} ({_timing(profile, 'operators')})"
        )
        if corridor is None:
            self.models_[key] = model
        return model, n_samples

    def solve(self, scene: PlanScene, method: PlanMethod, model, profile: StageProfile, say):
        """Stages ``program``, ``min_gamma``, ``solve``: a :class:`pfnav.program.budget.BudgetedSolution`
        (frame units) and the problem."""
        s, frame, tf = self.settings, scene.frame, scene.frame.time_factor
        task, v = scene.task, scene.vehicle
        kw = dict(
            initial=v.initial(frame.to_frame(task.start), scene.start_radius * frame.scale, task.start_heading, scene.basis),
            target=scene.target, obstacles=scene.obstacles, traversability=scene.b_program,
            control_bound=v.control_bound(), control_weight=s.control_weight, q_weight=s.q_weight,
            obstacle_margin=s.obstacle_margin_spacings * scene.spacing, sink_margin=scene.sink_margin,
            quadrature_per_spacing=scene.quadrature, curvature=v.curvature(),
        )  # fmt: skip
        with profile.stage("program"):
            problem = method.build(scene.basis, model, kw, scene.quadrature)
        say(
            f"program: {int(problem.active_mask.sum())} active centres, "
            f"{method.via.replace('_', ' ')} ({_timing(profile, 'program')})"
        )
        gamma = None if s.gamma == "auto" else float(s.gamma) / tf
        try:
            solved = method.solve(problem, gamma, tf, profile)
        except InfeasibleProblemError as exc:
            if exc.status != "infeasible":  # not solved, which is not "unreachable"
                raise
            g, st = task.goal, task.start
            raise InputError(
                f"goal ({g[0]:g}, {g[1]:g}) cannot be reached from start ({st[0]:g}, {st[1]:g}) "
                "by the learned dynamics: the program is infeasible even without a "
                "traversability budget (start or goal too close to an obstacle, or a passage "
                "narrower than the obstacle margin); expected a reachable goal"
            ) from None
        say(
            f"smallest feasible gamma: {solved.min_gamma * tf:.4g} b*s ({_timing(profile, 'min_gamma')})"
        )
        sol = solved.solution
        say(
            f"solution: {sol.status} by {sol.solver}, d2 v = {sol.traversability * tf:.4g} b*s "
            f"({_timing(profile, 'solve')})"
        )
        if not sol.success:
            g = "none" if solved.gamma is None else f"{solved.gamma * tf:g}"
            raise InfeasibleProblemError(
                f"the navigation program was not solved: {sol.solver} returned '{sol.status}' with gamma {g}",
                sol.status,
            )
        return solved, problem

    def closed_loop(self, scene: PlanScene, solved, problem, profile: StageProfile):
        """Stage ``closed_loop``: the feedback and the runs from the start (one per heading
        centre for a car with a free start heading)."""
        s, v, basis, fext = (
            self.settings,
            scene.vehicle,
            scene.basis,
            scene.frame.extent(scene.task.extent),
        )
        dyn = v.dynamics()
        data = FeedbackData.of(solved.solution, problem)
        fb = feedback_for(s.feedback, data, basis, dyn, v.candidates())
        t_max = s.t_max_factor * (fext[1] - fext[0] + fext[3] - fext[2])
        with profile.stage("closed_loop"):
            res = simulate(
                dyn, fb, v.starts(scene.frame.to_frame(scene.task.start), scene.task.start_heading),
                domain=basis.domain, target=scene.target, obstacles=scene.obstacles,
                traversability=scene.b_frame, dt=s.dt, t_max=t_max,
                noise=frame_noise(s, v), noise_seed=s.seed,
            )  # fmt: skip
        return fb, res

    # -- the public calls ---------------------------------------------------------------------
    def fit(self, extent, n_rbf: int | None = None, profile: StageProfile | None = None) -> Planner:
        """Learn the model for maps of ``extent`` at ``n_rbf`` centres along the longer side
        (default: ``settings.n_rbf``, which must then be a number); later plans on the same
        extent and resolution reuse it (:attr:`models_`)."""
        s = self._checked()
        n = s.n_rbf if n_rbf is None else n_rbf
        if n == "auto":
            raise InputError(
                "fit with n_rbf 'auto'; expected a number of centres (the resolution of "
                "'auto' depends on the task: plan once, and later plans reuse its model)"
            )
        extent = check_extent(extent)
        frame = self._frame(extent)
        vehicle = VEHICLES[s.vehicle](s, frame)
        basis = self._basis(vehicle, frame, extent, n)
        method = self._method(vehicle)
        model, n_samples = self.learn(
            basis, vehicle, method, profile or StageProfile(), lambda m: None
        )
        self.model_ = PlanModel(
            model, method.method, basis, extent, int(n), n_samples, model_settings(s)
        )
        return self

    # -- models in files and updates (pfnav.planning.model_file, pfnav.planning.update) -----
    def save_model(self, path):
        """Write the last model fitted or used (:attr:`model_`) to ``path`` (``.npz``)."""
        if self.model_ is None:
            raise InputError(
                "save_model before any fit or plan; expected Planner.fit or a plan first"
            )
        return self.model_.save(path)

    def load_model(self, path) -> Planner:
        """Use the model of ``path`` (:meth:`PlanModel.load`) for every later plan: the
        settings must agree with it (their ``n_rbf`` becomes the model's), and a map whose
        basis is not the model's is refused (:class:`InputError` naming both)."""
        model = PlanModel.load(path)
        self.settings = model.check_settings(self.settings, str(path))
        self.models_[model.key] = model.operators
        self.model_, self.loaded_ = model, (model, str(path))
        return self

    def replan(self, plan: TerrainPlan, **change) -> TerrainPlan:
        """``plan`` after a change of the map, start or goal, warm-started
        (:func:`pfnav.planning.update.replan`: ``window``, ``values``, ``obstacle_mask``,
        ``start``, ``goal``, ``start_heading``, ``log``, ``profile``)."""
        return replan(self, plan, **change)

    def plan(
        self,
        values,
        extent,
        start,
        goal,
        *,
        goal_radius: float | None = None,
        obstacles: Sequence[Disc] = (),
        obstacle_mask=None,
        obstacle_mask_label: str = "cell of the obstacle mask",
        start_heading: float | None = None,
        goal_heading: float | None = None,
        log: Callable[[str], None] | None = None,
        profile: StageProfile | None = None,
    ) -> TerrainPlan:
        """Plan from ``start`` to the goal disc (file units) on the map ``values`` (cells,
        axis 0 along x1) over ``extent`` ``(x1_min, x1_max, x2_min, x2_max)``.

        Returns the frozen :class:`TerrainPlan` (path, feedback, prediction, certificate,
        baseline, stage timings). Raises :class:`InputError` for bad input or a goal that
        cannot be reached; :class:`InfeasibleProblemError` when the solver fails.
        """
        if goal_radius is not None:
            inner = Planner(self.settings, goal_radius=goal_radius)._share(self)
            result = inner.plan(
                values, extent, start, goal, obstacles=obstacles, obstacle_mask=obstacle_mask,
                obstacle_mask_label=obstacle_mask_label, start_heading=start_heading,
                goal_heading=goal_heading, log=log, profile=profile,
            )  # fmt: skip
            self.model_ = inner.model_
            return result
        task = PlanTask.make(
            values, extent, start, goal, obstacles, obstacle_mask, obstacle_mask_label,
            start_heading, goal_heading,
        )  # fmt: skip
        return self.run(task, log or (lambda msg: None), profile or StageProfile())

    def _share(self, other: Planner) -> Planner:
        self.models_, self.loaded_ = other.models_, other.loaded_
        return self

    def run(self, task: PlanTask, say, profile: StageProfile, method_hook=None) -> TerrainPlan:
        """Every stage of one plan (module docstring); ``method_hook(method)`` may replace
        the :class:`PlanMethod` (an update's warm start)."""
        t_all = time.perf_counter()
        scene, method = self.scene(task, profile, say)
        method = method if method_hook is None else method_hook(method)
        if (
            self.loaded_ is not None
            and model_key(scene.basis, self.settings, method.method) != self.loaded_[0].key
        ):
            raise self.loaded_[0].mismatch(scene.basis, task.extent, self.loaded_[1])
        reference = BASELINES[self.settings.baseline](self.settings)
        big = reference.costly and 0 <= self.settings.baseline_process_cells <= task.values.size
        big = big and not scene.corridor  # a corridor needs the path first
        search = BaselineSearch(
            reference, task.values, task.extent, task.start, task.goal, scene.goal_radius,
            scene.blocked, background=big,
        )  # fmt: skip
        if big:
            say(
                f"baseline {reference.label}: searching {task.values.shape[0]} x {task.values.shape[1]} cells in a separate process"
            )
        try:
            if scene.corridor:
                scene = self.with_corridor(scene, search.result()[0], profile, say)
            model, n_samples = self.learn(
                scene.basis, scene.vehicle, method, profile, say, scene.corridor_mask
            )
            solved, problem = self.solve(scene, method, model, profile, say)
            fb, res = self.closed_loop(scene, solved, problem, profile)
            with profile.stage("baseline_wait"):  # 0 when it ran inline, before
                base_path, record = search.result()
        finally:
            search.close()
        profile.records.append(record)
        say(
            f"baseline {reference.label}: "
            + ("none run" if base_path is None else describe_baseline(base_path))
            + f" ({stage_text(record)})"
        )
        plan = self._plan_of(scene, method, solved, fb, res, n_samples, profile, t_all)
        plan = self._with_baseline(plan, base_path, task, say, _timing(profile, "closed_loop"))
        if scene.corridor_mask is None:
            n = max(scene.basis.shape[:2])
            self.model_ = PlanModel(
                model, method.method, scene.basis, task.extent, n, n_samples,
                model_settings(self.settings),
            )  # fmt: skip
            if method.via == "policy_iteration":
                plan = dataclasses.replace(plan, state=PlanState(task, n, solved.min_policy))
        return plan

    def with_corridor(self, scene: PlanScene, path, profile, say) -> PlanScene:
        """Stage ``corridor``: the centres within :data:`CORRIDOR_SPACINGS` spacings of the
        reference path (or, without a baseline, of the fast-marching optimum) stay; the rest
        of the grid becomes a wall of the program (:class:`pfnav.planning.refinement.CorridorWall`)."""
        task, frame = scene.task, scene.frame
        with profile.stage("corridor"):
            if path is None or not path.reached:
                path = FastMarchingBaseline(self.settings).search(
                    task.values,
                    task.extent,
                    task.start,
                    task.goal,
                    scene.goal_radius,
                    scene.blocked,
                )
            if not path.reached:
                raise InputError(
                    f"the reference path for the corridor did not reach the goal ({path.message}); "
                    "expected a reachable goal"
                )
            keep = (
                Disc(
                    frame.to_frame(task.start),
                    (scene.start_radius + scene.spacing / frame.scale) * frame.scale,
                ),
                Disc(frame.to_frame(task.goal), scene.goal_radius * frame.scale),
            )
            mask = path_corridor(
                scene.basis, frame.to_frame(path.path), CORRIDOR_SPACINGS * scene.spacing, keep
            )
            wall = CorridorWall(scene.basis, mask)
        say(
            f"corridor: {int(mask.sum())} of {mask.size} centres within {CORRIDOR_SPACINGS:g} "
            f"spacings of the reference path ({_timing(profile, 'corridor')})"
        )
        return dataclasses.replace(scene, obstacles=[*scene.obstacles, wall], corridor_mask=mask)

    def _plan_of(self, scene, method, solved, fb, res, n_samples, profile, t_all) -> TerrainPlan:
        s, tf = self.settings, scene.frame.time_factor
        runs = res.metrics
        ok = runs["reached"].to_numpy(bool) & ~runs["collided"].to_numpy(bool)
        # the plan's path: the fastest successful run (one run unless the heading is free)
        run = int(np.argmin(np.where(ok, runs["time"].to_numpy(float), np.inf))) if ok.any() else 0
        context = PlanContext(
            planner="pfnav", values=scene.task.values, extent=scene.task.extent, frame=scene.frame,
            basis=scene.basis, goal_radius=scene.goal_radius, start_radius=scene.start_radius,
            n_samples=n_samples, feedback_form=fb.form, control_scale=scene.vehicle.control_scale(),
            vehicle=scene.vehicle.name, operators=method.method,
            turning_radius=s.turning_radius if s.vehicle == "dubins" else None,
        )  # fmt: skip
        stages = profile.summary()
        seconds = {k: v["seconds"] for k, v in stages.items()}
        seconds["simulate"] = seconds.get("closed_loop", 0.0)
        seconds["total"] = time.perf_counter() - t_all
        plan = context.plan(
            res, fb, solved.solution, seconds,
            gamma=None if solved.gamma is None else solved.gamma * tf,
            min_gamma=None if solved.min_gamma is None else solved.min_gamma * tf, run=run,
        )  # fmt: skip
        return dataclasses.replace(
            plan, stages=stages, resolution=scene.resolution, feedback=fb, losses=solved.losses
        )

    @staticmethod
    def _with_baseline(plan: TerrainPlan, base_path, task, say, closed_loop_text) -> TerrainPlan:
        ref = None
        if base_path is not None and base_path.reached and len(base_path.path) > 1:
            ref = line_integral(base_path.path, GridTraversability(task.values, task.extent))
        plan = dataclasses.replace(plan, baseline=base_path, baseline_traversability=ref)
        if plan.n_runs > 1:
            say(f"closed loop from {plan.n_runs} start headings: {plan.runs_reached} reached")
        ratio = (
            "" if plan.baseline_ratio is None else f" ({plan.baseline_ratio:.3f} x the baseline)"
        )
        say(
            f"closed loop ({plan.feedback_form} feedback): "
            f"{'reached' if plan.reached else 'did not reach'} the goal, "
            f"int b ds {plan.traversability:.4g}{ratio}, length {plan.length:.4g}, time {plan.time:.4g} s "
            f"({closed_loop_text})"
        )
        return plan


def _timing(profile: StageProfile, name: str) -> str:
    return stage_text(next(r for r in reversed(profile.records) if r.name == name))


def plan(
    values, extent, start, goal, *, settings: PlanSettings | None = None, log=None, **kw
) -> TerrainPlan:
    """Plan once: ``Planner(settings, **setting_overrides).plan(values, extent, start, goal,
    ...)``; keyword arguments of :meth:`Planner.plan` go to the plan, the rest are settings."""
    plan_keys = {
        "goal_radius",
        "obstacles",
        "obstacle_mask",
        "obstacle_mask_label",
        "start_heading",
        "goal_heading",
        "profile",
    }
    plan_kw = {k: kw.pop(k) for k in list(kw) if k in plan_keys}
    return Planner(settings, **kw).plan(values, extent, start, goal, log=log, **plan_kw)


def plan_to_goal(
    values,
    extent,
    start,
    goal,
    *,
    obstacles: Sequence[Disc] = (),
    obstacle_mask=None,
    obstacle_mask_label: str = "cell of the obstacle mask",
    start_heading: float | None = None,
    goal_heading: float | None = None,
    settings: PlanSettings | None = None,
    log: Callable[[str], None] | None = log_stderr,
    profile: StageProfile | None = None,
) -> tuple[TerrainPlan, object]:
    """One plan with ``settings`` (:meth:`Planner.plan`); returns ``(plan, baseline_path)``.

    ``log`` receives one progress line per stage (default: stderr); ``profile`` may hold
    earlier stages (reading the map, its features) and collects the plan's.
    """
    result = Planner(settings).plan(
        values, extent, start, goal, obstacles=obstacles, obstacle_mask=obstacle_mask,
        obstacle_mask_label=obstacle_mask_label, start_heading=start_heading,
        goal_heading=goal_heading, log=log, profile=profile,
    )  # fmt: skip
    return result, result.baseline
