# Source of notebooks/05_terrains.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # Real terrain: the authors' two maps and a real DEM
#
# Single start point to a goal disc on three terrains (config key `terrains`):
#
# * `hill_and_pit` and `c_shaped`: the paper authors' own traversability sheets (`data/terrains/`,
#   MIT, Copyright (c) 2024 Joseph Moyalan), with their domains, starts and goals;
# * `dem`: matplotlib's real elevation model `jacksboro_fault_dem.npz`, traversability
#   `b = 0.4 N(elevation) + 0.4 N(slope) + 0.2 N(roughness)`.
#
# Planners: **(a)** pfnav's program (the paper's formulation: sink, obstacles as `v = 0`, control
# bounds, perspective cost with `c_k`, budget `gamma`, ratio feedback), **(b)** the authors' code
# variant (penalty objective `0.001 q'v + 0.999 b'v + 0.01 sum |w|^2/v`, `c_k = 1`,
# coefficient-wise feedback, bound 0.3), the grid optimum (Dijkstra on the cells) and the
# continuous optimum (fast marching). Every path is scored by `∫ b ds` of the bilinear map.
# Everything is computed by `pfnav.experiments.terrains`; this notebook only loads and shows.
#
# Inputs: the workflow's artefacts only (Snakemake computes them; the notebook rule passes
# `PFNAV_CONFIG`, the config the workflow ran with, and `PFNAV_RESULTS`, its results folder). A
# missing artefact stops the notebook with the snakemake target that builds it.

# %%
import matplotlib.pyplot as plt
import pandas as pd

from pfnav.experiments import terrains
from pfnav.io import read_json
from pfnav.workflow.notebook import experiment_config, require, results_root

EXPERIMENT = "terrains"
cfg = experiment_config(EXPERIMENT)
results_dir = results_root() / EXPERIMENT
names = list(cfg)  # the workflow's list of scenarios: the section's keys
require(*(results_dir / n / f for n in names for f in ("plans.npz", "plans.json")))
records = [read_json(results_dir / n / "plans.json") for n in names]

# %% [markdown]
# ## The comparison table
#
# `∫ b ds`, length and time of each path (time: simulated for (a) and (b); the fastest
# traversal at the speed bound for the optimal paths). Predicted `d2 v` against the simulated
# `∫ b dt` along the closed loop from the start point.

# %%
pd.set_option("display.precision", 3)
terrains.terrain_table(records)

# %% [markdown]
# ## Figures

# %%
for rec in records:
    name = rec["terrain"]
    d = results_dir / name
    fig = terrains.terrain_figure(cfg, name, d / "plans.npz", d / "plans.json")
    plt.show()

# %% [markdown]
# ## Seconds per stage of pfnav's planner

# %%
pd.DataFrame({r["terrain"]: r["planners"]["pfnav"]["seconds"] for r in records}).T

# %% [markdown]
# ## Guarantees that hold for any configuration (checked by nbval)

# %% [check]
# the optima bound every path from below (a planner regression would break this)
ok_fm, ok_plans = True, True
for rec in records:
    pl = rec["planners"]
    fm, grid = pl["fast_marching"]["traversability"], pl["grid_optimum"]["traversability"]
    ok_fm &= fm <= 1.01 * grid
    ok_plans &= {"pfnav", "grid_optimum", "fast_marching"} <= set(pl)
print("every scenario has (a), the grid optimum and fast marching:", ok_plans)
print("fast marching no worse than the grid optimum (1 %):", ok_fm)
print("scenarios shown are the config's:", [r["terrain"] for r in records] == names)

# %% [expected]
# every scenario has (a), the grid optimum and fast marching: True
# fast marching no worse than the grid optimum (1 %): True
# scenarios shown are the config's: True
