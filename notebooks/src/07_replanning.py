# Source of notebooks/07_replanning.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # Driving into an unknown map
#
# The suite's worlds (`pfnav.workflow.random_scenarios`: gridded hills, one to three obstacle discs, a start
# and a goal disc) driven by a vehicle that knows b and the obstacle cells only within its
# sensor radius of where it has been, a prior b elsewhere, and plans again every `T` seconds
# of driving (`pfnav.planning.drive`, config `replanning`). Baselines on the same worlds and
# sensor: fast marching from scratch every period, and the full-knowledge pfnav plan; every
# path is scored by `∫ b ds` on the true map, over the full-knowledge fast-marching optimum.
#
# This notebook only loads and shows the workflow's artefacts:
#
# * `figures/table_replanning.csv` (per vehicle and method) and
#   `figures/table_replanning_drives.csv` (per world and method), from
#   `snakemake --cores 2 replanning` (20 worlds a vehicle);
# * `figures/fig_replanning.png`: the track and the successive plans of one point drive and
#   one car drive.
#
# The workflow passes `PFNAV_RESULTS`; the figures folder is the one beside it. A missing
# artefact stops the notebook with the snakemake target that builds it.

# %%
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import pandas as pd

from pfnav.workflow.notebook import require, results_root

figures = results_root().parent / "figures"
require(
    figures / "table_replanning.csv",
    figures / "table_replanning_drives.csv",
    figures / "fig_replanning.png",
)
pd.set_option("display.precision", 3)

# %% [markdown]
# ## Per vehicle and method
#
# Reached and collided drives, `∫ b ds` over the fast-marching optimum and over the
# full-knowledge plan, seconds per update (every plan after the first) and plans per drive.

# %%
pd.read_csv(figures / "table_replanning.csv")

# %% [markdown]
# ## Per world

# %%
drives = pd.read_csv(figures / "table_replanning_drives.csv")
drives.pivot_table(index=["vehicle", "seed"], columns="method", values="ratio_fmm")

# %% [markdown]
# ## One point drive and one car drive
#
# The true map (dark: high b), the obstacles, the cells seen by the end (cyan), each
# successive plan (thin, from dark to light), the track (orange), the fast-marching drive
# (dashed) and the full-knowledge plan (dotted).

# %%
fig, ax = plt.subplots(figsize=(12, 5.6))
ax.imshow(mpimg.imread(figures / "fig_replanning.png"))
ax.set_axis_off()
plt.show()
