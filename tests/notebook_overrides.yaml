# Small configurations for the nbval runs of the notebooks (merged into config/config.yaml).
single_integrator:
  data: {n_samples: 20000}
  program: {compare_unconstrained: false}
  simulation: {n_trajectories: 20}
