# Source of notebooks/03_astar_comparison.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # The paper's A* comparison (Fig. 2, Table II), made fair
#
# Single integrator on the traversability map b2, from start A = (4.5, 3.2) and start B = (1.7, 4.2)
# to the target (0.7, 0.5) (paper Sec. V). Five planners on the same map: the P-F planner with the
# paper's gamma = 10, the same with a tight gamma, A* as the paper configures it (g = accumulated b
# of the cells entered, h = Euclidean distance), the exact optimum on the same grid graph
# (Dijkstra), and the continuous optimum of `∫ b ds` (fast marching). Every path is scored by one
# metric. Everything is computed by `pfnav.experiments.astar` from the `astar` section of
# `config/config.yaml`; this notebook only loads and shows.
#
# Inputs: the workflow's artefacts only (Snakemake computes them; the notebook rule passes
# `PFNAV_CONFIG`, the config the workflow ran with, and `PFNAV_RESULTS`, its results folder). A
# missing artefact stops the notebook with the snakemake target that builds it.

# %%
import matplotlib.pyplot as plt
import pandas as pd

from pfnav.experiments.astar import (
    EXPERIMENT,
    PLANNERS,
    comparison_files,
    fig2_astar_comparison,
    markdown_page,
)
from pfnav.io import read_json
from pfnav.workflow.notebook import experiment_config, require, results_root

cfg = experiment_config(EXPERIMENT)
results_dir = results_root() / EXPERIMENT
files = comparison_files(results_dir)
require(*files.values())
table, record = pd.read_csv(files["csv"]), read_json(files["json"])

# %% [markdown]
# ## The map b2
#
# A normalised elevation map: a sum of Gaussian hills (positive heights) and valleys (negative),
# scaled to [0, 1] over the domain, and forced smoothly to 0 on the target. Its terms:

# %%
pd.DataFrame(cfg["terrain"]["hills"])

# %% [markdown]
# ## Table II under one metric
#
# `cost` is `∫ b ds` along the path (bilinear b, arc length), `length` in metres, `paper_cost` the
# paper's figure (the sum of b over the path's own samples, so it grows with the number of samples
# `n_vertices`). The paper reports A* 8.24 vs P-F 6.1 from A and A* 9.34 vs P-F 4.3 from B.

# %%
shown = table.assign(planner=[PLANNERS[p] for p in table["planner"]])
shown.round(3)

# %%
# cost relative to the continuous optimum (fast marching) from the same start
best = table[table["planner"] == "fast_marching"].set_index("start")["cost"]
(
    table.assign(relative=table["cost"] / table["start"].map(best))
    .pivot(index="planner", columns="start", values="relative")
    .loc[[p for p in PLANNERS if p in set(table["planner"])]]
    .round(3)
)

# %% [markdown]
# ## Fig. 2: all paths over b2

# %%
fig = fig2_astar_comparison(cfg, results_dir)
plt.show()

# %% [markdown]
# ## The P-F planner: the program's prediction against simulation
#
# `predicted` is `d2 v` (expected `∫ b dt` for samples of h0), `simulated_h0` the mean over closed-loop
# runs from samples of h0, `int_b_dt` the run from the start point itself. With gamma = 10 the
# traversability constraint is inactive whenever `predicted` is below 10.

# %%
pd.DataFrame({(start, key): info for start, d in record["pf"].items() for key, info in d.items()}).T

# %% [markdown]
# ## Sensitivity to the grid spacing
#
# The grid planners re-run on other grids and scored on the same interpolant: `cost` barely moves,
# `paper_cost` scales with the number of cells on the path.

# %%
sweep = pd.DataFrame(record["resolution_sweep"])
sweep.pivot_table(
    index=["start", "planner"], columns="grid_spacing", values=["cost", "paper_cost"]
).round(3)

# %% [markdown]
# ## Notes of the table (as written to `figures/table2_astar_comparison.md`)

# %%
print(markdown_page(table, record).split("## Notes")[1].split("## Sensitivity")[0])

# %% [markdown]
# ## Checks that hold for any configuration (checked by nbval)

# %% [check]
base = table[table["planner"].isin(["astar_paper", "grid_optimum", "fast_marching"])]
cost = table.pivot(index="start", columns="planner", values="cost")
print("grid planners reached the target from every start:", bool(base["reached"].all()))
print(
    "fast marching no worse than the grid optimum (1 %):",
    bool((cost["fast_marching"] <= 1.01 * cost["grid_optimum"]).all()),
)
print(
    "grid optimum no worse than the paper's A* (1 %):",
    bool((cost["grid_optimum"] <= 1.01 * cost["astar_paper"]).all()),
)

# %% [expected]
# grid planners reached the target from every start: True
# fast marching no worse than the grid optimum (1 %): True
# grid optimum no worse than the paper's A* (1 %): True
