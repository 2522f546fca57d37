# Source of notebooks/01_single_integrator.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # Example 1: single integrator (the paper's Fig. 1)
#
# Off-road navigation of `xdot = u` on the traversability map b1, from the initial sets X01 and X02
# to the target XT1 around the obstacle Xu1, with the traversability budget gamma = 0.6
# (paper Sec. V, Example 1). Everything is computed by `pfnav.workflow.pipeline` from the `single_integrator`
# section of `config/config.yaml`; this notebook only loads and shows.
#
# Inputs: the workflow's artefacts only (Snakemake computes them; the notebook rule passes
# `PFNAV_CONFIG`, the config the workflow ran with, and `PFNAV_RESULTS`, its results folder). A
# missing artefact stops the notebook with the snakemake target that builds it.

# %%
import matplotlib.pyplot as plt
import pandas as pd

from pfnav.io import read_json
from pfnav.workflow.notebook import experiment_config, require, results_root
from pfnav.workflow.pipeline import artefacts, load_results
from pfnav.workflow.plotting import fig1_single_integrator

EXPERIMENT = "single_integrator"
cfg = experiment_config(EXPERIMENT)
results_dir = results_root() / EXPERIMENT
a = artefacts(results_dir)
require(*(a[k] for k in ("summary", "trajectories", "metrics", "solution_json")))
summary = read_json(a["summary"])

# %% [markdown]
# ## Summary of the closed-loop runs
#
# Predicted `d2 v` against the mean simulated `∫ b dt` over starts sampled from h0.

# %%
rows = {k: v for k, v in summary.items() if not isinstance(v, dict)}
pd.Series(rows, name="value").to_frame()

# %%
pd.DataFrame({"stage": list(summary["seconds"]), "seconds": list(summary["seconds"].values())})

# %% [markdown]
# ## Fig. 1: trajectories over b1, with and without the traversability constraint

# %%
fig = fig1_single_integrator(cfg, results_dir)
plt.show()

# %% [markdown]
# ## What the density predicts against what simulation measures
#
# Per-trajectory accumulated traversability `∫ b dt`; the dashed line is the program's prediction `d2 v`.

# %%
res = load_results(results_dir)
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.hist(res["metrics"]["int_b_dt"], bins=20, color="tab:purple", alpha=0.7, label="simulated")
ax.axvline(summary["traversability_predicted"], color="k", ls="--", label="predicted d2 v")
ax.axvline(summary["traversability_simulated"], color="tab:purple", label="simulated mean")
ax.set_xlabel("accumulated traversability per trajectory")
ax.legend()
plt.show()

# %% [markdown]
# ## Guarantees that hold for any configuration (checked by nbval)

# %% [check]
# what the figures and tables show must be what the workflow stored: recomputed here from
# the trajectories themselves, not read back from the summary
res = load_results(results_dir)
m = res["metrics"]
print("trajectories stored:", len(res["trajectories"]["states"]) == summary["n_trajectories"])
print("reached count matches the trajectories:", int(m["reached"].sum()) == summary["n_reached"])
print("collided count matches the trajectories:", int(m["collided"].sum()) == summary["n_collided"])
print("summary's gamma is the config's:", summary["gamma"] == cfg["program"]["gamma"])
print("solver status:", summary["solver_status"])

# %% [expected]
# trajectories stored: True
# reached count matches the trajectories: True
# collided count matches the trajectories: True
# summary's gamma is the config's: True
# solver status: optimal
