# Small configurations for the nbval runs of the notebooks (merged into config/config.yaml).
single_integrator:
  data: {n_samples: 20000}
  program: {compare_unconstrained: false}
  simulation: {n_trajectories: 20}
astar:
  data: {n_samples: 20000}
  simulation: {n_trajectories: 10}
  comparison: {grid_spacing: 0.1, resolution_sweep: [0.2]}
terrains:
  hill_and_pit: {paper: {n_rbf: 20}, authors: {n_samples: 8000}}
  c_shaped: {paper: {n_rbf: 14}, authors: {n_samples: 8000}}
  dem: {paper: {n_rbf: 20}}
nsdmd_timing:
  data: {samples_per_rbf: 30, holdout_samples: 4000}
  repeats: 1
  table: {shapes: [[6, 6], [8, 8], [8, 10]]}
  cvxpy: {time_limit: 30, scaling_sides: [5]}
  scaling: {ansdmd_sides: [6, 8, 10], nsdmd_sides: [6, 8]}
  example1: {overrides: {data: {n_samples: 10000}, program: {compare_unconstrained: false}, simulation: {n_trajectories: 10}}}
