# Every parameter of every pfnav experiment (one top-level key per experiment).
# Units: lengths in metres, time in seconds, angles in radians. gamma is the expected
# accumulated traversability E[int b(x(t)) dt] for a unit-mass initial density
# (FORMULATION.md section 1). Discs are {centre: [x1, x2], radius: r}.

single_integrator:            # the paper's Example 1 (Fig. 1)
  seed: 0                     # snapshot sampling
  dynamics: {kind: single_integrator}
  domain: {lower: [-3.0, -3.0], upper: [3.0, 3.0]}
  basis:
    shape: [25, 25]           # 625 RBFs, spacing d = 0.25
    sigma_factor: 0.5         # sigma = 0.5 d (paper Sec. V)
    cutoff: 4.0               # psi truncated beyond 4 sigma (error <= 3.4e-4 of the peak)
  data:
    n_samples: 40000
    dt: 0.01
    sampling: sobol
  operators:
    method: ansdmd
    regularization: 0.0
    drop_tolerance: 1.0e-3    # generator entries below 1e-3 of the largest are dropped
  sets:
    initial:                  # X01, X02 (both stick out of X below x2 = -3; h0 is uniform on X0 within X)
      - {centre: [1.5, -2.25], radius: 1.0}
      - {centre: [-1.5, -2.25], radius: 1.0}
    target: {centre: [0.0, 2.0], radius: 1.0}       # XT1
    obstacles:
      - {centre: [0.0, 0.0], radius: 1.0}           # Xu1
  terrain:
    # b1: normalised elevation of a synthetic terrain: two hills beside the obstacle on
    # the direct routes, a low hill below it, and rising ground beyond the side edges, so
    # that the cheap (low-b) routes are valleys one to two metres out from the obstacle.
    kind: gaussian_hills
    hills:
      - {centre: [-1.25, 0.1], height: 1.0, width: 0.5}
      - {centre: [1.25, 0.1], height: 1.0, width: 0.5}
      - {centre: [-4.3, 0.5], height: 1.3, width: 1.0}
      - {centre: [4.3, 0.5], height: 1.3, width: 1.0}
      - {centre: [0.0, -0.9], height: 0.6, width: 0.5}
    zero_on_target_blend: 0.5 # b rises smoothly from 0 on XT1 to the terrain 0.5 m out
  program:
    gamma: 0.6
    control_bound: [1.0, 1.0]   # |u_j| <= 1 m/s
    control_weight: [1.0, 1.0]  # R = I
    q_weight: 1.0               # weight of the distance-to-target cost q
    obstacle_margin: 0.25       # v_k = 0 for centres within Xu1 inflated by one spacing
    sink_margin: -0.5           # sink N_eps: centres within 0.5 m of XT1's centre are dropped
    boundary_layers: 2          # no outward flux on the two outermost layers of centres
    quadrature_per_spacing: 3
    curvature: null
    unit_cost_weights: false
    compare_unconstrained: true # also solve without the gamma constraint, to show it matters
    solver: CLARABEL
  simulation:
    n_trajectories: 200         # starts sampled uniformly from h0 (X01 and X02 within X)
    seed: 1
    dt: 0.01
    t_max: 30.0
    feedback: ratio

astar:                        # the paper's A* comparison (Sec. V, Fig. 2, Table II), made fair
  seed: 2                     # snapshot sampling
  dynamics: {kind: single_integrator}
  domain: {lower: [-0.5, -0.5], upper: [5.5, 5.5]}   # holds A, B and the target with >= 1 m to spare
  basis:
    shape: [25, 25]           # 625 RBFs, spacing d = 0.25 (as Example 1)
    sigma_factor: 0.5
    cutoff: 4.0
  data:
    n_samples: 40000
    dt: 0.01
    sampling: sobol
  operators:
    method: ansdmd
    regularization: 0.0
    drop_tolerance: 1.0e-3
  sets:
    # One program per start: h0 is uniform on a disc of one RBF spacing around the start
    # (a point mass has no coefficients in the basis). The P-F path is the closed loop
    # from the start point itself.
    initial:
      - {centre: [4.5, 3.2], radius: 0.25}   # start A
      - {centre: [1.7, 4.2], radius: 0.25}   # start B
    target: {centre: [0.7, 0.5], radius: 0.3}
    obstacles: []
  terrain:
    # b2: normalised elevation of a synthetic terrain with six hills and three valleys.
    # The straight lines from A and B to the target cross the hills at (2.6, 1.9) and
    # (1.1, 2.6); a valley at (2.4, 3.6)-(3.3, 2.9) and a pass between the two hills offer
    # cheaper detours. Flat ground maps to about 0.4.
    kind: gaussian_hills
    hills:
      - {centre: [2.6, 1.9], height: 1.0, width: 0.55}
      - {centre: [1.1, 2.6], height: 0.9, width: 0.5}
      - {centre: [3.6, 4.3], height: 0.7, width: 0.6}
      - {centre: [4.3, 1.2], height: 0.8, width: 0.6}
      - {centre: [0.2, 4.6], height: 0.5, width: 0.5}
      - {centre: [4.9, 4.9], height: 0.4, width: 0.5}
      - {centre: [2.4, 3.6], height: -0.6, width: 0.6}
      - {centre: [3.3, 2.9], height: -0.5, width: 0.45}
      - {centre: [1.6, 0.4], height: -0.4, width: 0.5}
    zero_on_target_blend: 0.3 # b rises smoothly from 0 on the target to the terrain 0.3 m out
  program:
    gamma: 10.0               # the paper's value
    control_bound: [1.0, 1.0]
    control_weight: [1.0, 1.0]
    q_weight: 1.0
    obstacle_margin: 0.0
    sink_margin: 0.0          # sink: the 4 centres inside the target disc
    boundary_layers: 1        # measured: with 2, 79 and 89 of 100 h0 runs reached (stalls
                              # near the lower face at (1.2, -0.2)); with 1, 100 and 100
    initial_fit: nonnegative  # h0 is a disc of one spacing: its L2 projection rings negative
    quadrature_per_spacing: 3
    curvature: null
    unit_cost_weights: false
    compare_unconstrained: false
    solver: CLARABEL
  simulation:
    n_trajectories: 100       # per start, sampled from its h0: checks predicted d2 v
    seed: 3
    dt: 0.01
    t_max: 40.0
    feedback: ratio
  comparison:
    start_names: [A, B]       # labels of sets.initial, in order
    grid_spacing: 0.05        # m; planning grid of the three baselines (121 x 121 cells)
    metric_step: 0.01         # m; resampling step of the line integral int b ds
    heuristic_weight: 1.0     # A*: h = weight * Euclidean distance (m); 1.0 is the paper's
    fmm_b_floor: 1.0e-3       # fast marching: b floored at 1e-3 max b (b = 0 on the target)
    fmm_order: 2
    tight_gamma_factor: 1.05  # extra P-F row with gamma = 1.05 x the smallest feasible gamma (null: none)
    resolution_sweep: [0.025, 0.05, 0.1, 0.2]   # m; A* and grid optimum re-run on these grids
