# conda env create -f environment/environment.yml && conda activate pfnav && pip install -e . --no-deps
# Same pins as environment/requirements.txt (tests/project/test_environment.py checks that they agree).
name: pfnav
channels:
  - conda-forge
  - bioconda
dependencies:
  - python=3.11
  - numpy=2.4.6
  - scipy=1.17.1
  - cvxpy=1.9.3
  - clarabel=0.11.1
  - pandas=3.1.2
  - matplotlib=3.11.2
  - pyyaml=6.0.3
  - tqdm=4.70.1
  - scikit-image=0.26.0
  - scikit-fmm=2025.6.23
  - rasterio=1.4.4
  - pyproj=3.7.2
  - ompl=2.0.1
  - jupyter=1.1.1
  - nbconvert=7.18.0
  - nbformat=5.11.1
  - ipykernel=7.4.0
  - nbval=0.11.0
  - snakemake=9.27.1
  - snakemake-executor-plugin-cluster-generic=1.0.9
  - snakemake-executor-plugin-slurm=2.8.0
  - pytest=9.0.3
  - pytest-benchmark=5.2.3
  - ruff=0.17.7
  - mutmut=3.8.1
