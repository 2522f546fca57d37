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
