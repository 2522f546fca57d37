# Source of notebooks/06_robustness.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # Beyond the paper: backends, the random-scenario suite, logged drives, noise, scale
#
# Every table and figure here is a workflow artefact in `figures/` (this notebook only loads
# and shows them):
#
# * `figures/table_backends_quick.csv`: every operator backend (`pfnav.learning.backends`) on every
#   pipeline experiment, with the soundness check (`pfnav.program.soundness`), but the car's A-NSDMD
#   runs (config `backend_comparison.full_only`; every pair: `figures/table_backends.csv`,
#   `snakemake --cores 2 backends_full`);
# * `figures/table_suite_quick*.csv`, `figures/fig_suite_quick.png`: the seeded
#   random-scenario suite (`pfnav.workflow.random_scenarios`), ten seeds per vehicle, frozen settings;
# * `figures/table_dubins_logged.csv`: Example 2 from a log of random-policy drives;
# * `figures/fig_noise.png`: noise-free and noise-aware plans against a path follower under process noise;
# * `figures/table_scale.csv`, `figures/fig_scale.png`, `figures/fig_convergence.png`: the
#   resolution sweep.
#
# The workflow passes `PFNAV_RESULTS`; the figures folder is the one beside it. A missing
# artefact stops the notebook with the snakemake target that builds it.

# %%
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import pandas as pd

from pfnav.workflow.notebook import require, results_root

figures = results_root().parent / "figures"
TABLES = [
    "table_backends_quick.csv",
    "table_suite_quick.csv",
    "table_suite_quick_statistics.csv",
    "table_dubins_logged.csv",
    "table_scale.csv",
]
PICTURES = ["fig_suite_quick.png", "fig_noise.png", "fig_scale.png", "fig_convergence.png"]
require(*(figures / name for name in TABLES + PICTURES))
pd.set_option("display.precision", 3)


def show(name):
    fig, ax = plt.subplots(figsize=(10, 6))
    ax.imshow(mpimg.imread(figures / name))
    ax.set_axis_off()
    plt.show()


# %% [markdown]
# ## Every backend on every experiment
#
# Predicted `E[∫ b dt]` against the closed loop, the relaxation ratio (prediction over the
# lower bound `E_h0[T] / v_max` no vehicle can beat; below 0.9 the program exploits the
# operator), the closed loop's `∫ b ds` over fast marching's, and the smallest off-diagonal
# generator entry (negative: not a Markov generator).

# %%
pd.read_csv(figures / "table_backends_quick.csv")

# %% [markdown]
# ## The random-scenario suite

# %%
pd.read_csv(figures / "table_suite_quick_statistics.csv")

# %%
show("fig_suite_quick.png")

# %% [markdown]
# ## Example 2 from logged drives

# %%
pd.read_csv(figures / "table_dubins_logged.csv")

# %% [markdown]
# ## Process noise: noise-free and noise-aware plans against a path follower

# %%
show("fig_noise.png")

# %% [markdown]
# ## Resolution and scale

# %%
pd.read_csv(figures / "table_scale.csv")

# %%
show("fig_scale.png")

# %%
show("fig_convergence.png")
