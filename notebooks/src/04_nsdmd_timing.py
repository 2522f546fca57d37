# Source of notebooks/04_nsdmd_timing.ipynb: rebuild with python tools/make_notebook.py
# ruff: noqa: B018

# %% [markdown]
# # Table I: exact NSDMD beside A-NSDMD (paper Sec. IV-A)
#
# The paper times NSDMD (positivity and the Markov property imposed exactly, a convex QP) against its
# approximation A-NSDMD (least squares, then row normalisation) at 500, 1000 and 1500 RBFs in MATLAB.
# Here: the same comparison with an exact NSDMD (`pfnav.learning.nsdmd.nsdmd`, certified optimal) and its cvxpy
# reference, the quality of the operators (EDMD, A-NSDMD, NSDMD), and what each operator does to
# Example 1. Everything is computed by `pfnav.experiments.nsdmd_timing`, `.nsdmd_example1` and
# `.nsdmd_table` from the `nsdmd_timing` section of `config/config.yaml`; this notebook only
# loads and shows.
#
# Inputs: the workflow's artefacts only (Snakemake computes them; the notebook rule passes
# `PFNAV_CONFIG`, the config the workflow ran with, and `PFNAV_RESULTS`, its results folder). A
# missing artefact stops the notebook with the snakemake target that builds it.

# %%
import pandas as pd

import pfnav.experiments.nsdmd_table as table1
import pfnav.experiments.nsdmd_timing as nt
from pfnav.io import read_json
from pfnav.workflow.notebook import experiment_config, require, results_root

EXPERIMENT = nt.EXPERIMENT
cfg = experiment_config(EXPERIMENT)
results_dir = results_root() / EXPERIMENT
# Table I and Example 1; the scaling sweep (scaling.json) is its own target, table1_scaling
files = {k: p for k, p in nt.files(results_dir).items() if k != "scaling"}
require(*files.values())
records = {k: read_json(p) for k, p in files.items()}

# %% [markdown]
# ## Table I: seconds to build the three P-F matrices (median of `repeats` runs, same data)
#
# Basis evaluation, Gram matrices and generators included. `nsdmd_cvxpy_note` says why a reference
# time is missing (the child process is stopped at the configured limit).

# %%
table = table1.table_frame(records["table_runs"])
table[table1.TABLE_COLUMNS]

# %%
pd.Series(records["table_runs"]["machine"], name="machine").to_frame()

# %% [markdown]
# ## Operator quality
#
# Smallest entry, Markov residual `max |K 1 - 1|`, fit residual on the training data, and the
# one-step prediction error of `Psi(Y)` on held-out samples relative to standing still (`K = I`).

# %%
quality = table[
    ["n_rbf"]
    + [c for c in table.columns if c.split("_", 1)[0] in nt.METHODS and not c.endswith("seconds")]
]
quality.set_index("n_rbf").T

# %% [markdown]
# ## Seconds against the number of RBFs
#
# The sweep to 5000 RBFs (A-NSDMD) and 2025 (NSDMD), with the cvxpy reference at 36-144 RBFs, is
# not part of the paper's targets (about 4 minutes on every core): `snakemake --cores 2
# table1_scaling` writes `figures/fig_operator_scaling.png` and `figures/table1_nsdmd_scaling.md`
# (the agreement of the fast solver with cvxpy, the fitted slopes).

# %% [markdown]
# ## What the choice does to Example 1
#
# 'as configured' runs the `single_integrator` experiment with only the operator method changed;
# 'consistent h0' fits the coefficients of h0 nonnegative and zero on the obstacle's centres
# (see the docstring of `pfnav.experiments.nsdmd_example1.stage_example1`).

# %%
table1.example1_frame(records["example1"])

# %% [markdown]
# ## Guarantees that hold for any configuration (checked by nbval)

# %% [check]
rows = records["table_runs"]["rows"]
print("NSDMD operators nonnegative:", all(r["nsdmd"]["min_entry"] >= 0 for r in rows))
print("NSDMD Markov residual <= 1e-8:", all(r["nsdmd"]["markov_residual"] <= 1e-8 for r in rows))
print("fast NSDMD certified optimal:", all(s == "optimal" for r in rows for s in r["nsdmd_status"]))

# %% [expected]
# NSDMD operators nonnegative: True
# NSDMD Markov residual <= 1e-8: True
# fast NSDMD certified optimal: True
