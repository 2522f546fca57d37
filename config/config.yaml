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
