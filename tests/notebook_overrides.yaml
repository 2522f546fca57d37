# Small configurations for the nbval runs of the notebooks: merged into config/config.yaml,
# validated, and computed by conftest.py before the notebooks only load and show them.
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
# the TINY scene of tests/experiments/test_dubins.py (a half-size scene on a 13 x 13 x 8 grid)
dubins:
  domain: {lower: [-2.0, -2.0, -3.141592653589793], upper: [4.0, 4.0, 3.141592653589793]}
  basis: {shape: [13, 13, 8]}
  data: {n_samples: 20000}
  sets:
    initial: [{centre: [2.5, 2.5], radius: 0.5}]
    target: {centre: [-0.5, -0.5], radius: 0.5}
    obstacles: [{centre: [1.0, 1.0], radius: 0.5}]
  terrain:
    kind: gaussian_hills
    hills:
      - {centre: [2.5, 0.5], height: 1.0, width: 0.6}
      - {centre: [-3.0, 1.0], height: 1.0, width: 0.8}
    zero_on_target_blend: 0.25
  program: {gamma: 1.0, obstacle_margin: 0.6, sink_margin: -0.25, compare_unconstrained: false}
  simulation: {n_trajectories: 40, t_max: 15.0}
dubins_curvature:
  domain: {lower: [-2.0, -2.0, -3.141592653589793], upper: [4.0, 4.0, 3.141592653589793]}
  basis: {shape: [13, 13, 8]}
  data: {n_samples: 20000}
  sets:
    initial: [{centre: [2.5, 2.5], radius: 0.5}]
    target: {centre: [-0.5, -0.5], radius: 0.5}
    obstacles: [{centre: [1.0, 1.0], radius: 0.5}]
  terrain:
    kind: gaussian_hills
    hills:
      - {centre: [2.5, 0.5], height: 1.0, width: 0.6}
      - {centre: [-3.0, 1.0], height: 1.0, width: 0.8}
    zero_on_target_blend: 0.25
  program: {gamma: 1.0, obstacle_margin: 0.6, sink_margin: -0.25, compare_unconstrained: false}
  simulation: {n_trajectories: 40, t_max: 15.0}
