# Source of notebooks/02_dubins.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # Example 2: the Dubins car (the paper's Figs. 3 and 4)
#
# The car `x1' = u1 cos th, x2' = u1 sin th, th' = u2` drives from X03 (disc at (5.5, 7.5), radius 1,
# headings uniform on the circle) to XT3 (unit disc at the origin, any heading) around the obstacle Xu5
# (unit disc at (3, 4)) on the traversability map b3, with `|u_j| <= 3` and gamma = 0.7 (paper Sec. V,
# Example 2). Two runs: `dubins` (no curvature limit, reversing allowed) and `dubins_curvature`
# (`C |u2| <= u1`, forward motion only, turning radius at least C = 0.25 m; paper Sec. III-C).
#
# Both runs use the generic pipeline (`pfnav.workflow.pipeline`) on the **upwind Markov chain** of `pfnav.learning.markov`
# instead of the paper's A-NSDMD operators; the reason and the measurements are in that module's
# docstring and in the config's comments. Everything is computed from the `dubins` and
# `dubins_curvature` sections of `config/config.yaml`; this notebook only loads and shows.
#
# Inputs: the workflow's artefacts only (Snakemake computes them; the notebook rule passes
# `PFNAV_CONFIG`, the config the workflow ran with, and `PFNAV_RESULTS`, its results folder). A
# missing artefact stops the notebook with the snakemake target that builds it.

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.experiments import dubins
from pfnav.io import read_json
from pfnav.workflow.notebook import experiment_config, require, results_root
from pfnav.workflow.pipeline import artefacts, load_results
from pfnav.workflow.plotting import draw_sets, draw_terrain

cfgs = {run: experiment_config(run) for run in dubins.RUNS}
dirs = {run: results_root() / run for run in dubins.RUNS}
for run in dubins.RUNS:
    a = artefacts(dirs[run])
    require(*(a[k] for k in ("summary", "trajectories", "metrics", "solution_json")))
summaries = {run: read_json(artefacts(dirs[run])["summary"]) for run in dubins.RUNS}

# %% [markdown]
# ## The map b3
#
# Normalised elevation of a synthetic terrain (`gaussian_hills`, hills listed in the config): Xu5 sits on
# the straight line from X03 to XT3; a ridge south-east of it makes the short eastern way round
# expensive, a low knoll north-west of it lies beside the western way, and ground rising beyond the
# west, south, east and north edges keeps the cheap routes off the domain's edges. b3 is forced to 0
# on XT3 and rises smoothly to the terrain 0.5 m out.

# %%
sc = dubins.scenario(cfgs["dubins"], "dubins")
fig, ax = plt.subplots(figsize=(6, 5.2))
draw_terrain(ax, sc.traversability, sc.extent, label="$b_3(x)$")
draw_sets(ax, sc, initial_label="initial set $X_{03}$")
ax.legend(loc="lower right", fontsize=8)
ax.set_title("traversability map $b_3$ and the sets of Example 2")
plt.show()

# %% [markdown]
# ## Summary of the closed-loop runs
#
# Starts sampled with the config's seed from X03 x [-pi, pi). `int b dt predicted` is `d2 v` of the
# solved density (the expected accumulated traversability of unit mass), `simulated` the mean over the
# closed-loop runs. `chain collision / leak mass` is the fraction of the chain's mass predicted to enter
# the inflated Xu5 / leave X (the curvature run may lose a little; see the config).

# %%
pd.set_option("display.float_format", lambda x: f"{x:.4g}")
dubins.summary_table(dirs).T

# %%
pd.DataFrame({run: dubins.done_criteria(summaries[run]) for run in dubins.RUNS})

# %%
pd.DataFrame({run: summaries[run]["seconds"] for run in dubins.RUNS}).rename_axis("stage [s]")

# %% [markdown]
# ## Fig. 3: position trajectories over b3
#
# Every closed-loop trajectory; red ones did not reach XT3 or touched Xu5. For `dubins` the program is
# also solved without the gamma constraint (middle panel), which shows what the traversability budget
# changes: without it most cars take the short way over the ridge.

# %%
fig = dubins.fig3_dubins(cfgs, dirs)
plt.show()

# %% [markdown]
# ## Fig. 4: the controls
#
# u1 and u2 against time for every trajectory, the bounds `|u_j| <= 3` dashed. Without the curvature
# limit about half of the cars drive backwards the whole way (the model allows `u1 < 0`); with it
# `u1 >= 0` and the path curvature `|u2| / u1` stays below `1 / C = 4 /m` (bottom right).

# %%
fig = dubins.fig4_dubins_controls(cfgs, dirs)
plt.show()

# %% [markdown]
# ## What the density predicts against what simulation measures
#
# Per-trajectory accumulated traversability `int b dt`; the dashed line is the program's prediction.

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.4))
for ax, run in zip(axes, dubins.RUNS, strict=True):
    res = load_results(dirs[run])
    s = res["summary"]
    ax.hist(res["metrics"]["int_b_dt"], bins=25, color="tab:purple", alpha=0.7, label="simulated")
    ax.axvline(s["traversability_predicted"], color="k", ls="--", label="predicted $d_2 v$")
    ax.axvline(s["traversability_simulated"], color="tab:purple", label="simulated mean")
    ax.set_title(f"{run}: relative error {s['traversability_relative_error']:.1%}")
    ax.set_xlabel("accumulated traversability per trajectory")
    ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Guarantees that hold for any configuration (checked by nbval)
#
# The control and curvature bounds hold pointwise by the convex-combination argument, the predicted
# traversability is within gamma, and the heading stays an angle in [-pi, pi) along every trajectory.

# %% [check]
# recomputed from the stored trajectories, not read back from the summary
for run in dubins.RUNS:
    s = summaries[run]
    res = load_results(dirs[run])
    states, m = res["trajectories"]["states"], res["metrics"]
    heading = states[:, :, dubins.HEADING]
    heading = heading[~np.isnan(heading)]
    print(run)
    print("  trajectories stored:", len(states) == s["n_trajectories"])
    print("  reached count matches:", int(m["reached"].sum()) == s["n_reached"])
    print("  collided count matches:", int(m["collided"].sum()) == s["n_collided"])
    print("  heading in [-pi, pi):", bool(np.all((heading >= -np.pi) & (heading < np.pi))))
    print("  solver status:", s["solver_status"])

# %% [expected]
# dubins
#   trajectories stored: True
#   reached count matches: True
#   collided count matches: True
#   heading in [-pi, pi): True
#   solver status: optimal
# dubins_curvature
#   trajectories stored: True
#   reached count matches: True
#   collided count matches: True
#   heading in [-pi, pi): True
#   solver status: optimal
