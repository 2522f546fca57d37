"""Planning to a goal on a traversability map: the planning core of the command line, the
library and the workflow.

Catalog::

    planner      Planner (fit / plan), plan (one call), plan_to_goal (the CLI's entry)
    task         PlanTask (the checked task), PlanScene (in the frame), model_key
    settings     PlanSettings: every setting, its default, help text and CLI flag
    vehicles     PointVehicle, DubinsVehicle (VEHICLES), HeadingDisc
    methods      PlanMethod: the operator backend and the solve path (policy iteration
                 where the program is an MDP, Clarabel otherwise)
    resolution   choose_resolution (--rbf auto), the cost models
    refinement   path_corridor, corridor_snapshots: a fine grid in a coarse path's corridor
    baselines    fast marching / grid optimum / none (BASELINES), BaselineSearch
    results      TerrainPlan (the frozen plan), PlanningFrame, PlanContext
    progress     progress lines
    model_file   PlanModel: a learned model in one file (Planner.save_model / load_model)
    update       replan: a plan after a change of the map, start or goal, warm-started
    drive        Sensor, drive, drive_fast_marching: driving into a map known only within a
                 sensor radius, a plan every T seconds (import pfnav.planning.drive)

The point robot's default is the project's best path: the upwind Markov chain, solved by
policy iteration with a budget of 1.01 x the smallest feasible gamma and the speed bound
``|u|_2 <= speed``, and the value feedback (a one-step look-ahead on the value function).
"""

from pfnav.planning.baselines import (
    BASELINE_PROCESS_STAGE,
    BASELINES,
    BaselineSearch,
    FastMarchingBaseline,
    GridOptimumBaseline,
    NoBaseline,
    PlanBaseline,
)
from pfnav.planning.methods import PlanMethod, local_nonnegative_fit, solve_path
from pfnav.planning.planner import Planner, PlanScene, PlanTask, model_key, plan, plan_to_goal
from pfnav.planning.progress import describe_baseline, log_stderr, stage_text
from pfnav.planning.resolution import (
    BASE_N_RBF,
    BASE_N_RBF_BY_VIA,
    COST_MODELS,
    PASSAGE_SPACINGS,
    SINK_SPACINGS,
    ResolutionChoice,
    basis_shape,
    choose_resolution,
    n_rbf_for_spacing,
    predicted_seconds,
)
from pfnav.planning.results import PlanContext, PlanningFrame, TerrainPlan
from pfnav.planning.settings import (
    MAP_QUADRATURES,
    PlanSettings,
    parse_baseline,
    parse_baseline_cells,
    parse_budget,
    parse_gamma,
    parse_headings,
    parse_rbf,
    setting,
)
from pfnav.planning.vehicles import (
    FORWARD_ONLY_RADIUS,
    VEHICLES,
    DubinsVehicle,
    HeadingDisc,
    PointVehicle,
    wrap_angle,
)

__all__ = [
    "BASE_N_RBF", "BASE_N_RBF_BY_VIA", "CORRIDOR_SPACINGS", "BASELINE_PROCESS_STAGE", "BASELINES", "COST_MODELS", "FORWARD_ONLY_RADIUS",
    "MAP_QUADRATURES", "PASSAGE_SPACINGS", "SINK_SPACINGS", "VEHICLES",
    "BaselineSearch", "DubinsVehicle", "FastMarchingBaseline", "GridOptimumBaseline",
    "HeadingDisc", "NoBaseline", "PlanBaseline", "PlanContext", "PlanMethod", "PlanScene",
    "PlanSettings", "PlanTask", "Planner", "PlanningFrame", "PointVehicle", "ResolutionChoice",
    "TerrainPlan", "basis_shape", "choose_resolution", "describe_baseline", "local_nonnegative_fit",
    "log_stderr", "model_key", "n_rbf_for_spacing", "parse_baseline", "parse_baseline_cells",
    "parse_budget", "parse_gamma", "parse_headings", "parse_rbf", "plan", "plan_to_goal", "predicted_seconds",
    "setting", "solve_path", "stage_text", "wrap_angle",
]  # fmt: skip
