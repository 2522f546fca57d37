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

nsdmd_timing:                 # the paper's Table I (Sec. IV-A): exact NSDMD beside A-NSDMD, timed
  seed: 4                     # snapshot sampling per size; held-out data use seed + 1
  dynamics: {kind: single_integrator}
  domain: {lower: [-3.0, -3.0], upper: [3.0, 3.0]}   # Example 1's box
  basis:
    sigma_factor: 0.5         # sigma = 0.5 d, as everywhere
    cutoff: 4.0
  data:
    samples_per_rbf: 40       # Q = 40 P snapshot pairs (Example 1 has 64 per RBF)
    dt: 0.01
    sampling: sobol
    holdout_samples: 20000    # fresh samples for the one-step prediction error
  repeats: 3                  # every timing is the median of this many runs on the same data
  table:
    shapes: [[20, 25], [25, 40], [30, 50]]        # 500, 1000, 1500 RBFs (the paper's rows)
    paper_nsdmd_seconds: [18.7, 99.88, 400.2]     # paper Table I, MATLAB on an i7-10700K
    paper_ansdmd_seconds: [10.2, 53.86, 162.97]
  cvxpy:
    solver: CLARABEL
    time_limit: 60            # s; the reference's child process is stopped after this
    memory_limit_gb: 8
    scaling_sides: [6, 8, 10, 12]                 # n x n grids (36 ... 144 RBFs) for its own series
  scaling:
    ansdmd_sides: [20, 30, 40, 50, 71]   # n x n grids, up to 71^2 = 5041 RBFs
    nsdmd_sides: [20, 30, 40, 45]        # up to 45^2 = 2025 RBFs
  example1:
    experiment: single_integrator   # Example 1 rerun with each operator method
    methods: [edmd, ansdmd, nsdmd]
    overrides: {}                   # merged into that experiment's config (tests: smaller)

terrains:                     # real terrain: the authors' two maps and a real DEM (issue 6)
  # One start point per scenario. (a) pfnav's program (the paper's formulation) through
  # pfnav.experiments.terrains.plan_to_goal -- the same function as `pfnav plan`; (b) the
  # authors' public MATLAB code (penalty objective, c_k = 1, coefficient-wise feedback,
  # bound 0.3); the grid optimum of int b ds (Dijkstra on the cells). Maps: data/terrains/
  # (authors' sheets, MIT, see the README there); orientation "lower": the sheet's column
  # index runs along x1 and row 0 is at x2_min (their code flattens A'(:) against
  # ndgrid(x1, x2) centres).
  hill_and_pit:
    file: data/terrains/hill_and_pit.csv
    orientation: lower
    extent: [-3.5, 3.5, -3.5, 3.5]   # authors' domain, m
    normalise_max: true              # their code divides the sheet by its max (1.5)
    start: [-3.0, -3.0]
    goal: [3.0, 3.0]
    paper:
      n_rbf: 28                 # 28 x 28 = one RBF per cell, centres on the cell centres (as theirs)
      sigma_factor: 0.5         # sigma = 0.5 spacing (paper)
      samples_per_rbf: 40       # 31360 Sobol samples
      seed: 0
      dt: 0.01
      # EDMD with Tikhonov weight 1e-3 (relative to trace(G)/P). Measured on this map with
      # b replaced by a constant: unregularised, the predicted time to the sink was 28-36 s
      # (3 seeds) against a 7.7 s straight line and 100 samples per RBF made it worse (65 s,
      # goal not reached); with 1e-3 it was 15.5-16.5 s and the closed loop went straight.
      regularization: 1.0e-3
      drop_tolerance: 1.0e-3
      gamma: auto               # gamma = gamma_factor x the smallest feasible gamma (an LP)
      gamma_factor: 1.2
      operators: ansdmd         # the paper's operator (pfnav plan's point default is the chain)
      speed: 0.3                # |u_j| <= 0.3 m/s, the authors' bound, so times compare
      goal_radius: 0.65         # m, 2.5 spacings; sink: centres more than one spacing inside
      start_radius: null        # h0 uniform on a disc of one spacing (0.26 m) around the start
      sink_margin_spacings: 1.0
      obstacle_margin_spacings: 1.0
      boundary_layers: 2
      t_max_factor: 3.0         # closed loop stops after 3 x (w1 + w2) / speed = 140 s
      quadrature_per_spacing: null   # auto: enough nodes per spacing to see every cell (3..8)
      q_weight: 1.0             # cost q'v: q = distance to the sink
      control_weight: 1.0       # R = I in the perspective cost
      cutoff: 4.0               # RBFs truncated beyond 4 sigma
      frame_size: 7.0           # planning frame: longer side mapped to 7, speed to 1
      solver: CLARABEL
    authors:
      dis: 10.5                 # their s = 0.49 * 10.5 / 27 = 0.19 m (sigma = 0.135 m)
      n_samples: 20000          # uniform, one step of dt = 0.01 with u = 0, e1, e2
      sampling: uniform
      dt: 0.01
      seed: 0
      control_bound: 0.3
      h_value: 1000.0           # h = 1e3 on the centres in a 1 x 1 box around the start
      h_box: 1.0
      weights: [0.001, 0.999, 0.01]   # q'v, b'v, sum (w1^2 + w2^2) / v
      regularization: 0.0       # their code: plain EDMD. Measured: with a's 1e-3 their density
                                # piles on the x1 = -3.5 face and the feedback stalls by the start
      drop_tolerance: 1.0e-3
      sim_dt: 0.01
      t_max: 140.0
  c_shaped:
    file: data/terrains/c_shaped.csv
    orientation: lower
    extent: [-2.5, 2.5, -2.5, 2.5]
    normalise_max: true              # max is 1 already
    start: [-0.875, 0.125]           # inside the C's pocket
    goal: [1.625, 0.125]             # behind the C's back
    paper:
      n_rbf: 20                 # one RBF per cell
      sigma_factor: 0.5
      samples_per_rbf: 40
      seed: 0
      dt: 0.01
      regularization: 1.0e-3
      drop_tolerance: 1.0e-3
      gamma: auto
      gamma_factor: 1.2
      operators: ansdmd         # the paper's operator (pfnav plan's point default is the chain)
      speed: 0.3
      goal_radius: 0.55         # m, 2.1 spacings
      start_radius: null
      sink_margin_spacings: 1.0
      obstacle_margin_spacings: 1.0
      boundary_layers: 2
      t_max_factor: 3.0
      quadrature_per_spacing: null
      q_weight: 1.0
      control_weight: 1.0
      cutoff: 4.0
      frame_size: 7.0
      solver: CLARABEL
    authors:
      dis: 6.0                  # s = 0.49 * 6 / 19 = 0.155 m
      n_samples: 20000
      sampling: uniform
      dt: 0.01
      seed: 0
      control_bound: 0.3
      h_value: 1000.0
      h_box: 1.0
      weights: [0.001, 0.999, 0.01]
      regularization: 0.0       # their code: plain EDMD
      drop_tolerance: 1.0e-3
      sim_dt: 0.01
      t_max: 100.0
  dem:
    # matplotlib's sample DEM jacksboro_fault_dem.npz (344 x 403, 3 arc-second, Tennessee),
    # projected to km east/north of its south-west corner (30.0 x 31.9 km).
    source: jacksboro
    weights: [0.4, 0.4, 0.2]    # b = 0.4 N(elevation) + 0.4 N(slope) + 0.2 N(roughness)
    window: 3                   # roughness: std of elevation over 3 x 3 cells
    start: [15.0, 2.0]          # km: south edge, in the dissected high plateau
    goal: [15.0, 30.0]          # km: north edge; the straight line crosses the plateau
    paper:
      n_rbf: 30                 # 30 x 28 RBFs, spacing about 1.1 km
      sigma_factor: 0.5
      samples_per_rbf: 40
      seed: 0
      dt: 0.01
      regularization: 1.0e-3
      drop_tolerance: 1.0e-3
      gamma: auto
      gamma_factor: 1.2
      operators: ansdmd         # the paper's operator (pfnav plan's point default is the chain)
      speed: 0.005              # km/s (18 km/h per axis)
      goal_radius: 2.0          # km
      start_radius: null
      sink_margin_spacings: 1.0
      obstacle_margin_spacings: 1.0
      boundary_layers: 2
      t_max_factor: 3.0
      quadrature_per_spacing: null
      q_weight: 1.0
      control_weight: 1.0
      cutoff: 4.0
      frame_size: 7.0
      solver: CLARABEL

dubins: &dubins               # the paper's Example 2 (Figs. 3 and 4): Dubins car, no curvature limit
  seed: 0                     # snapshot sampling
  dynamics: {kind: dubins}    # x1' = u1 cos th, x2' = u1 sin th, th' = u2
  domain:                     # X = [-3, 9]^2 x heading; the heading is an angle in [-pi, pi)
    lower: [-3.0, -3.0, -3.141592653589793]
    upper: [9.0, 9.0, 3.141592653589793]
    periodic: [2]
  basis:
    # 18 x 18 x 8 = 2592 RBFs (paper: about 2500). 8 headings, spaced 45 degrees, are the 8
    # directions of the chain's move stencil (operators.stencil), so mass at a centre's
    # heading moves straight along it; 18 per position axis gives a spacing of 0.706 m,
    # below the 1 m radius of every set. Periodic in the heading (no duplicate end centre).
    shape: [18, 18, 8]
    sigma_factor: 0.5         # sigma = 0.5 d (paper Sec. V): 0.353 m, 0.393 rad
    cutoff: 4.0
  data:
    n_samples: 100000
    dt: 0.01
    sampling: sobol
  operators:
    # Upwind Markov chain on the RBF centres (pfnav.learning.markov), not the paper's A-NSDMD: the
    # A-NSDMD generators are central-difference-like (half their off-diagonal mass is
    # negative) and the program exploits that; measured on this example: at best 27 of 40
    # starts reached XT3 with A-NSDMD (2-4 collided; 400k samples changed nothing), 40 of
    # 40 with the chain. The velocities at the centres are still learned from the snapshots.
    method: upwind
    bandwidth: 0.5            # velocity kernel width / sigma: the chain runs 2 % (not 7.5 %) slow
    stencil: diagonal         # 8-neighbour moves in the position plane (less sideways spread)
  sets:
    initial:                  # X03; headings uniform on the circle
      - {centre: [5.5, 7.5], radius: 1.0}
    target: {centre: [0.0, 0.0], radius: 1.0}       # XT3, any heading
    obstacles:
      - {centre: [3.0, 4.0], radius: 1.0}           # Xu5
  terrain:
    # b3: normalised elevation of a synthetic terrain. Xu5 sits on the straight line from
    # X03 to XT3; a ridge south-east of it makes the short eastern way round expensive, a
    # low knoll north-west of it lies beside the western way, and ground rising beyond the
    # west, south, east and north edges keeps the cheap routes off the domain's edges.
    kind: gaussian_hills
    hills:
      - {centre: [5.0, 3.0], height: 1.0, width: 1.2}
      - {centre: [1.0, 6.5], height: 0.5, width: 1.0}
      - {centre: [-5.0, 3.0], height: 1.2, width: 1.5}
      - {centre: [3.0, -5.0], height: 1.2, width: 1.5}
      - {centre: [11.0, 3.0], height: 1.2, width: 1.5}
      - {centre: [2.0, 11.0], height: 1.2, width: 1.5}
    zero_on_target_blend: 0.5 # b3 rises smoothly from 0 on XT3 to the terrain 0.5 m out
  program:
    gamma: 0.7
    control_bound: [3.0, 3.0] # |u1| <= 3 m/s, |u2| <= 3 rad/s
    control_weight: [1.0, 1.0]
    q_weight: 1.0
    obstacle_margin: 0.706    # centres within Xu5 inflated by one spacing carry no mass
    sink_margin: -0.5         # sink: the centres within 0.5 m of XT3's centre
    quadrature_per_spacing: 2
    curvature: null
    collision_budget: 0.0     # chain mass allowed into the inflated obstacle (fraction)
    leak_budget: 0.0          # chain mass allowed out through the faces of X (fraction)
    loss_penalty: 0.0         # objective charge per unit of lost mass (none can be lost here)
    # No-approach rows: centres on the 2 outer layers at each face / within 2 spacings of
    # the inflated Xu5 carry no flux towards it. Without them 1-3 % of the cars backed out
    # of the top edge next to X03 or cut the corner of Xu5 (4 simulation seeds x 200).
    boundary_layers: 2
    obstacle_layers: 2
    compare_unconstrained: true # also solve without gamma, to show what it changes
    solver: CLARABEL
    solver_options: {tol_feas: 1.0e-7} # the residual stalls near Clarabel's default 1e-8
  simulation:
    n_trajectories: 200       # starts uniform on X03 x [-pi, pi)
    seed: 1
    dt: 0.01
    t_max: 20.0
    feedback: ratio

dubins_curvature:             # Example 2 with the curvature constraint (paper Sec. III-C)
  # The scene (seed, dynamics, domain, basis, data, operators, sets, terrain) is dubins'
  # (YAML merge key), and scene_from makes the workflow reuse its snapshots and operators
  # instead of computing the same ones twice (the config check requires the scene equal).
  <<: *dubins
  scene_from: dubins
  program:
    gamma: 0.7
    control_bound: [3.0, 3.0]
    control_weight: [1.0, 1.0]
    q_weight: 1.0
    # Curvature C |u2| <= u1 (forward motion, turning radius >= C = 0.25 m, curvature
    # <= 4 /m). X03 reaches within 0.5 m of the top edge and a car may start heading
    # straight at it, so with forward motion only C must stay below 0.5 m; 0.25 m leaves
    # half of that as margin.
    curvature: 0.25
    obstacle_margin: 1.0      # 1.4 spacings: a car that cannot swerve needs a wider berth
    sink_margin: -0.5
    quadrature_per_spacing: 2
    # The chain moves in jumps of one spacing (0.7 m), so a forward-only chain cannot turn
    # inside a tighter radius and loses a little mass at the top edge and past Xu5 however
    # it steers (measured minimum 0.5 %). Allow at most 5 %, and charge lost mass 300 in
    # the objective (a whole trip costs about 65) so that losing it does not pay: the
    # optimum then loses about 1 %.
    collision_budget: 0.05
    leak_budget: 0.05
    loss_penalty: 300.0
    # no no-approach rows: with forward motion only, a centre heading at a face or at Xu5
    # cannot meet them (the program is infeasible); the curvature bound does the steering
    boundary_layers: 0
    obstacle_layers: 0
    compare_unconstrained: false
    solver: CLARABEL
    solver_options: {tol_feas: 1.0e-7} # the residual stalls near Clarabel's default 1e-8
  simulation: {n_trajectories: 200, seed: 1, dt: 0.01, t_max: 20.0, feedback: ratio}

backend_comparison:           # every operator backend on every pipeline experiment (issue 9)
  experiments: [single_integrator, astar, dubins, dubins_curvature]
  backends:                   # each entry replaces the experiment's `operators` and merges `program`
    ansdmd:                   # the paper's A-NSDMD, moment form P = U^T
      operators: {method: ansdmd, regularization: 0.0, drop_tolerance: 1.0e-3}
    ansdmd_coefficient:       # A-NSDMD in coefficient form G^-1 U^T G (FORMULATION.md 3)
      operators: {method: ansdmd, form: coefficient, regularization: 0.0, drop_tolerance: 1.0e-3}
    upwind:                   # the upwind Markov chain (pfnav.learning.markov)
      operators: {method: upwind, bandwidth: 0.5, stencil: diagonal}
      program: {initial_fit: null}   # the chain's source is h0's cell masses
  # pairs only the target backends_full runs (figures/table_backends.csv); the default run's
  # figures/table_backends_quick.csv leaves them out: the car's A-NSDMD rows, 7 of the 9
  # job-minutes of the comparison, show the failure docs/results/robustness.md documents
  full_only:
    dubins: [ansdmd, ansdmd_coefficient]
    dubins_curvature: [ansdmd, ansdmd_coefficient]

suite:                        # seeded random scenarios (issue 9): pfnav.workflow.random_scenarios, pfnav.experiments.suite
  # Every scenario runs with these frozen settings; nothing is tuned per seed. Lengths that
  # depend on the basis are in basis spacings d (the vehicle's largest position spacing).
  # Dev seeds start at 0; the held-out range starts at 1000 and is only for checking that
  # settings chosen on the dev seeds carry over.
  seed_sets:                  # name -> vehicle -> [first seed, count]
    suite: {single_integrator: [0, 50], dubins: [0, 20]}
    suite_quick: {single_integrator: [0, 10], dubins: [0, 10]}
    suite_heldout: {single_integrator: [1000, 20], dubins: [1000, 10]}
  default_backend: upwind
  seed_set_backends:          # seed set -> the backends it runs (default: all of `backends`)
    suite_quick: [upwind]     # the default run: the default backend only (A-NSDMD on the
                              # Dubins car takes ~80 CPU s per scenario); `suite` runs both
  world:
    extent: [0.0, 10.0, 0.0, 10.0]        # x1_min, x1_max, x2_min, x2_max (m)
    terrain:                  # gridded_hills: hills sampled on a 60 x 60 grid, normalised to [0, 1]
      grid_shape: [60, 60]
      n_hills: [4, 8]         # inclusive range of the number of hills (and pits)
      height: [-1.0, 1.0]     # amplitude; negative: a pit
      width: [0.8, 2.5]       # standard deviation of each hill, m
      centre_margin: 2.0      # hill centres drawn up to 2 m beyond the extent
      zero_on_target_blend: 0.5   # b rises from 0 on the target to the map 0.5 m out
    obstacles: {count: [1, 3], radius: [0.4, 0.9]}
    start_radius: 0.5         # h0 uniform on this disc (m)
    target_radius: 1.0        # m
    min_separation: 6.0       # m between the start's and the target's centres
    clearance_spacings: 1.0   # start and target discs clear obstacles and edges by 1 d
    max_draws: 1000           # rejection sampling limit (an error beyond it)
  soundness:
    cells: 241                # fast-marching nodes per axis (h = 0.042 m)
    grid_error_spacings: 1.5  # subtracted from the first-order T, in h max(b) (measured error <= 0.9)
    h0_samples: 4000          # samples of h0 for E[T(x0)]
  vehicles:
    single_integrator:
      basis: {shape: [25, 25], sigma_factor: 0.5, cutoff: 4.0}   # d = 0.417 m
      data: {samples_per_rbf: 64, dt: 0.01, sampling: sobol}      # as Example 1
      program:
        gamma: null           # no traversability budget: the soundness check reads E[int b dt]
        control_bound: [1.0, 1.0]
        control_weight: [1.0, 1.0]
        q_weight: 1.0
        obstacle_margin_spacings: 1.0
        sink_margin_spacings: -0.5    # sink: centres within target radius - 0.5 d of its centre
        quadrature_per_spacing: 3
        curvature: null
        compare_unconstrained: false
        solver: CLARABEL
      simulation: {n_trajectories: 50, dt: 0.01, t_max: 40.0, feedback: ratio}
    dubins:
      basis: {shape: [15, 15, 8], sigma_factor: 0.5, cutoff: 4.0}  # d = 0.714 m, 8 headings
      data: {samples_per_rbf: 40, dt: 0.01, sampling: sobol}       # Example 2: 39 per RBF
      program:
        gamma: null
        control_bound: [3.0, 3.0]
        control_weight: [1.0, 1.0]
        q_weight: 1.0
        obstacle_margin_spacings: 1.0
        sink_margin_spacings: -0.5
        quadrature_per_spacing: 2
        curvature: null
        compare_unconstrained: false
        solver: CLARABEL
        solver_options: {tol_feas: 1.0e-7}
      simulation: {n_trajectories: 50, dt: 0.01, t_max: 20.0, feedback: ratio}
  backends:                   # operators section and the program keys that only it reads
    upwind:                   # the data-driven upwind Markov chain, Example 2's settings
      operators: {method: upwind, bandwidth: 0.5, stencil: diagonal}
      # obstacle_layers 1 (Example 2 has 2): measured on the Dubins dev seeds 0-9 (50 starts
      # each), 2 layers closed narrow gaps between obstacles (462/500 reached, seed 4 17/50),
      # 0 let 11/500 collide, 1 reached 497/500 with 0 collisions; held-out 1000-1005: 300/300
      program: {boundary_layers: 2, obstacle_layers: 1, collision_budget: 0.0,
                leak_budget: 0.0, loss_penalty: 0.0}
      vehicles:
        single_integrator:    # the planning core's default (pfnav plan, pfnav.Planner;
          # pfnav.planning.methods.pipeline_defaults): the chain's program as an MDP, solved
          # by policy iteration with a budget of 1.01 x its smallest feasible gamma; the value
          # feedback (a look-ahead on the value function, which does not stall where two
          # routes tie). One no-approach layer at the faces and none at obstacles: the removed
          # fluxes imply those rows (a zero collision budget already removes every move into
          # an obstacle). |u|_2 <= 1: the core's isotropic speed in the suite's units
          planning_core: true
          program: {speed_bound: 1.0}
        dubins:               # the planning core's reversing car (pfnav plan --vehicle dubins
          # --reverse; pfnav.planning.methods.pipeline_defaults): policy iteration with a budget
          # of 1.01 x the smallest value of the gamma row per distance, one face layer and no
          # obstacle layers, the value feedback. Measured (50 starts per world): dev 0-19
          # 997/1000 reached, 0 collided, median 1.091 x fast marching; held-out 1000-1009
          # 498/500, 0, 1.067 (1.2 x per time, the default until 2026-12-24: 1000/1000,
          # 1.132; 500/500, 1.146; docs/cli.md). Before, Clarabel with the ratio feedback: dev
          # 925/1000 (seed 18 infeasible, 12 29/50), 1.381; held-out 500/500, 3 collided, 1.205. Without the value feedback's
          # longer holds where no candidate descends: dev 973/1000 (seeds 5, 12, 18 stalled,
          # turning in place); at 1.5 x: 974/1000
          planning_core: true
    ansdmd:                   # the paper's operator, Example 1's settings
      operators: {method: ansdmd, regularization: 0.0, drop_tolerance: 1.0e-3}
      program: {boundary_layers: 2, initial_fit: nonnegative, unit_cost_weights: false}

suite_cli:                    # `pfnav plan` with its defaults on every suite scenario (issue 20): pfnav.experiments.suite_cli
  # Each scenario of the seed sets below (suite.seed_sets) is written as a map file and
  # planned by the command line as a user would: start, goal, goal radius, obstacles and the
  # vehicle, nothing else. Its own target (`snakemake --cores 2 suite_cli`), not in `all`.
  seed_sets: [suite, suite_heldout]
  vehicles: [single_integrator, dubins]
  extra_args: []              # appended to every command line; empty: the CLI's defaults (tests: a small --rbf)

replanning:                   # driving into an unknown map (issue 24): pfnav.planning.drive, pfnav.experiments.replanning
  # On the suite's worlds (suite.world, the same seeds' maps, starts, goals and obstacles)
  # the vehicle knows b and the obstacle cells only within the sensor radius of where it has
  # been, a prior b elsewhere, and plans again every `period` seconds of driving from what
  # it has seen. Baselines on the same worlds and sensor: fast marching from scratch every
  # period, and the full-knowledge pfnav plan. Its own targets (`snakemake --cores 2
  # replanning`, `replanning_quick`), not in `all`. Nothing is tuned per world.
  seed_sets:                  # name -> vehicle -> [first seed, count] (suite worlds)
    replanning: {single_integrator: [0, 20], dubins: [0, 20]}
    replanning_quick: {single_integrator: [0, 2], dubins: [0, 2]}
  sensor:
    radius: 2.0               # m: b and obstacles known on cells within 2 m of the track
    prior: pessimistic        # b of the unseen cells: prior_values[prior]
    # the suite's maps are normalised to [0, 1]: pessimistic = the worst b, optimistic the
    # best (with 0 the unseen is free: measured on seed 1 the point drove 21 m for a 6 m
    # trip, 2.1 x the full-knowledge cost, exploring; the pessimistic prior 1.19 x)
    prior_values: {optimistic: 0.0, pessimistic: 1.0}
  period: 1.0                 # T: seconds of driving between two sensings (and plans)
  horizon: 1.0                # seconds of each plan's simulated closed loop (>= period)
  t_max: 60.0                 # seconds of driving before a drive is given up
  vehicles:                   # each vehicle's plan settings (pfnav.planning.PlanSettings keys)
    single_integrator:        # the point: the planning core's defaults on the suite's 25 x 25
      # basis (50 x 50, the --rbf auto choice, takes 0.5-1 s an update: measured on seed 0)
      {vehicle: point, n_rbf: 25, speed: 1.0, baseline: none}
    dubins:                   # the suite's car: it may back up (suite.vehicles.dubins: |u1| <= 3,
      # no curvature bound, as Example 2's), its program an MDP, solved by policy iteration
      # and updated warm (the forward-only car is on policy iteration too since issue 21, not
      # yet measured driving); the suite's basis 15 x 15 x 8 and its sink (the goal disc
      # less 0.5 spacings)
      {vehicle: dubins, reverse: true, n_rbf: 15, sink_margin_spacings: 0.5, speed: 1.0,
       baseline: none}
  fast_marching:              # the baseline: pooled_fast_marching from scratch every period
    max_side: 1000            # its grid limit (the suite's maps: 60 x 60 cells)
    clearance_cells: 1.0      # known obstacle cells grown by 1 cell diagonal (0.24 m) before
                              # each search: without it the optimal path cuts between the
                              # cells' centres into the disc (tests/planning/test_replanning.py)
  figure:                     # the worlds whose drives the figure draws (each drive again,
    # its plans simulated to the goal): two where replanning changed the route (the point's
    # 1.19 x and the car's 2.85 x the full-knowledge cost; most drives follow that plan)
    seeds: {single_integrator: 1, dubins: 18}

scale:                        # issue 10: seconds, memory and path quality against the basis size
  maps:                       # map name (pfnav.experiments.scale.MAPS) -> where its scene comes from
    astar:                    # the A* comparison's map b2 from start A
      section: astar
      start: 0                # index into astar.sets.initial (start A)
      quadrature_per_spacing: 2
      fmm_grid_spacing: 0.01  # m; fast-marching reference and the scoring grid (601 x 601)
      simulation: {dt: 0.01, t_max: 40.0, seed: 3, feedback: ratio}
    jacksboro:                # the terrains experiment's DEM (km), its start and goal
      section: terrains
      scenario: dem
      start_radius: 1.0       # km: h0 uniform on this disc around the start, the same at every P
      data_dt: 0.01
      quadrature_per_spacing: 4   # b varies on the DEM's 75-93 m cells
      fmm_grid_spacing: 0.05  # km (600 x 638 nodes)
      simulation: {dt: 0.05, t_max: 200.0}   # 0.05 km a step at 1 km/s (d / 6 at 100^2)
  backends: [upwind]
  sides: [25, 50, 100]        # P = side^2 centres: the workflow's figures/table_scale.csv
  sides_large: [200, 300]     # its own target, figures/table_scale_large.csv (minutes each)
  samples_per_rbf: 30         # snapshots per centre
  seed: 5
  bandwidth: 0.5              # velocity kernel, units of sigma (as the Dubins chain)
  stencil: diagonal
  program:                    # the program of every case (keys of pfnav.program.problem.build_problem)
    # a tight budget: gamma = 1.01 x the program's own smallest feasible gamma (an LP), so
    # the program minimises E[int b dt] rather than trading time against control effort;
    # with |u|_2 <= 1 the speed is the same in every direction and int b dt = int b ds at
    # full speed (with only the box |u_j| <= 1 the diagonal is sqrt 2 faster). Measured,
    # A* map at 50^2: 1.05 x leaves the closed loop 5.1 % above fast marching (the program
    # spends the slack on control effort), 1.01 x 1.6 %
    gamma: null               # used when neither rule below is set (null: no budget)
    gamma_over_min: 1.01      # gamma = this x minimum_gamma (null: off)
    gamma_over_fmm: null      # gamma = this x fast marching's int b ds from the start (null: off)
    control_bound: [1.0, 1.0]
    speed_bound: 1.0          # |u|_2 <= 1 (null: the box alone)
    boundary_layers: 1
    # the chain's program with zero loss budgets is an MDP: policy iteration (pfnav.program.mdp)
    # solves it exactly with a duality-gap certificate, O(P^1.2) measured against Clarabel's
    # interior point (~P^2.1 beyond 10^4; its LP alone took 230 CPU s at 200^2)
    solver_options: {via: policy_iteration}
  reference_solve:            # the same program again by Clarabel on the small sides (not in the total)
    max_side: 100             # cases of at most 100^2 centres
    solver_options: {via: conic, tol_feas: 1.0e-7}   # at 200^2 Clarabel's tight solve stalls just above 1e-8
  fmm: {b_floor: 1.0e-3, order: 2}   # fast marching (b floored at 1e-3 max b: b = 0 on the A* target)
  soundness: {cells: 401, grid_error_spacings: 1.5, h0_samples: 4000}   # relaxation ratio (pfnav.program.soundness)
  n_trajectories: 20          # closed loops from samples of h0 (simulated vs predicted)
  refinement:                 # solve coarse, refine in its corridor (pfnav.planning.refinement), both maps
    pairs: [[25, 50], [25, 100], [50, 100]]   # [coarse side, fine side]: figures/table_refinement.csv
    pairs_large: [[50, 200]]  # added in figures/table_refinement_large.csv (minutes each)
    density_fraction: 0.01    # corridor: coarse cells with v >= 1 % of max v ...
    dilation_cells: 3         # ... grown by 3 fine cells ...
    b_variation: 0.2          # ... plus fine centres where b spans >= 20 % of its range over 3 x 3 cells
    variation_reach_cells: 6  #     within 6 fine cells of the coarse support
    sprinkle_per_cell: 1      # snapshots kept per wall cell (every velocity window needs one)

dubins_logged:               # Example 2 learned from a log of random-policy drives (issue 13)
  seed: 0                     # drive starts, controls and noise
  dynamics: {kind: dubins}
  domain:
    lower: [-3.0, -3.0, -3.141592653589793]
    upper: [9.0, 9.0, 3.141592653589793]
    periodic: [2]
  basis: {shape: [18, 18, 8], sigma_factor: 0.5, cutoff: 4.0}   # as dubins
  data:
    # drives of the car under smoothly varying random controls (u_j = L_j tanh(z_j(t)),
    # z_j a sum of 4 random sinusoids of angular frequency up to 1 / correlation_time),
    # started at Sobol points across X and cut where they leave X; as many transitions as
    # dubins's designed data (100 000 samples x 3 flows)
    n_transitions: 300000
    n_steps: 15               # per drive (0.15 s): many short drives, so that every kernel
                              # window sees many independent controls
    dt: 0.01
    control_bound: [3.0, 3.0] # the program's bounds
    correlation_time: 0.5     # s
    noise: 0.0                # process noise s in the log (state units per sqrt(s))
  operators:
    method: upwind            # the chain of pfnav.learning.markov, velocities by local regression
    bandwidth: 0.5            # kernel window / sigma, as dubins
    stencil: diagonal
    min_samples: 10.0         # coverage: centres with fewer effective samples are unknown
    diffusion: false          # add the diffusion learned from the residuals (noisy logs)
  sets:
    initial:
      - {centre: [5.5, 7.5], radius: 1.0}
    target: {centre: [0.0, 0.0], radius: 1.0}
    obstacles:
      - {centre: [3.0, 4.0], radius: 1.0}
  terrain:                    # b3, as for dubins
    kind: gaussian_hills
    hills:
      - {centre: [5.0, 3.0], height: 1.0, width: 1.2}
      - {centre: [1.0, 6.5], height: 0.5, width: 1.0}
      - {centre: [-5.0, 3.0], height: 1.2, width: 1.5}
      - {centre: [3.0, -5.0], height: 1.2, width: 1.5}
      - {centre: [11.0, 3.0], height: 1.2, width: 1.5}
      - {centre: [2.0, 11.0], height: 1.2, width: 1.5}
    zero_on_target_blend: 0.5
  program:                    # as dubins, except where the learned drift needs room
    gamma: 0.7
    control_bound: [3.0, 3.0]
    control_weight: [1.0, 1.0]
    q_weight: 1.0
    obstacle_margin: 0.706
    sink_margin: -0.5
    quadrature_per_spacing: 2
    curvature: null
    # The regression learns a small drift f (0.1-0.2 m/s; the car has none) that the
    # controls cannot switch off, and moves into unknown centres leave the chain: with
    # zero budgets the program was infeasible. Allow 2 % loss and charge it 300 (a trip
    # costs about 65), as dubins_curvature does.
    collision_budget: 0.02
    leak_budget: 0.02
    loss_penalty: 300.0
    # 1, not 2, no-approach layers at the faces: X03 has source centres on the second
    # layer below the top face, and a heading along the face with a learned drift towards
    # it cannot meet the row there
    boundary_layers: 1
    obstacle_layers: 2
    compare_unconstrained: false
    solver: CLARABEL
    # with 1e-7 Clarabel stopped at 'optimal_inaccurate' (measured, 15 min under load)
    solver_options: {tol_feas: 1.0e-6, tol_gap_abs: 1.0e-6, tol_gap_rel: 1.0e-6}
  simulation: {n_trajectories: 200, seed: 1, dt: 0.01, t_max: 20.0, feedback: ratio}

noise:                        # noise sweep (issues 13, 22): noise-free and noise-aware plans vs pure pursuit
  levels: [0.0, 0.05, 0.1, 0.2, 0.3, 0.4]   # process noise s, state units per sqrt(s), every coordinate
  noise_seed: 11              # the same noise draws for every law at each level
  collision_probability: 0.01 # epsilon of the budgeted noise-aware plan: P(hit) <= epsilon
  terrain:                    # terrain-dependent noise s(x) = s0 + s1 r(x), r the map's roughness in [0, 1]
    - {s0: 0.1, s1: 0.3}      # 0.1 on the smoothest ground (tops, valleys), 0.4 on the roughest flanks
  planner:                    # fast-marching optimum of int b ds that the follower tracks
    grid_spacing: 0.05        # m
    obstacle_clearance: 0.25  # m: cells within obstacle radius + 0.25 m are blocked
    b_floor: 1.0e-3
  examples:                   # starts: the example's simulation.seed; its solution.npz
    single_integrator:
      n_trajectories: 100
      t_max: 30.0
      follower: {lookahead: 0.4, speed: 1.0}                      # |u| = 1 m/s
      noise_aware:            # the example's program on the chain, with the diffusion of s
        operators: {method: upwind, bandwidth: 0.5, stencil: diagonal}   # from its snapshots
        program:              # replace the example's settings (gamma 0.6 and the rest stay)
          obstacle_margin: 0.25   # as Example 1: the blocked cells cover Xu1 (with 0 the cells
                                  # cut by its edge are free, and 5 % collided at s = 0.2)
          boundary_layers: 0  # no no-approach rows: the noise pushes across them anyway;
                              # the exit probability is counted and charged instead
          leak_budget: 1.0    # no exit budget (starts lie on the bottom face of X)
          loss_penalty: 300.0 # per unit of collided or exited mass (a trip costs about 5):
                              # with 30 the budgeted plan at s = 0.5 sent 38 % out of X
          solver_options: {via: policy_iteration}
        feedback: policy      # the policy, defined at every centre (pfnav.control.feedback.policy_feedback)
    dubins:
      n_trajectories: 100
      t_max: 20.0
      follower: {lookahead: 0.7, speed: 2.0, turn_bound: 3.0, min_speed_fraction: 0.2}
      noise_aware:
        operators: {method: upwind, bandwidth: 0.5, stencil: diagonal}   # as dubins
        program:              # gamma 0.7, obstacle_margin 0.706 and the rest as dubins
          boundary_layers: 0
          obstacle_layers: 0
          leak_budget: 1.0
          loss_penalty: 300.0 # as dubins_curvature (a trip costs about 65)
          solver_options: {via: policy_iteration}
        feedback: policy
dubins_planners:              # issue 12: Example 2's car against OMPL (target `dubins_planners`, not in the default run)
  # OMPL plans from the same 200 starts as pfnav's closed loops (each run's `simulation`
  # seed and count, headings included) on the same map b3 and sets; the obstacle disc is
  # inflated by the run's program.obstacle_margin (0.706 m / 1.0 m), as pfnav's program
  # keeps its mass off the inflated disc. Objective: int b ds. Paths are scored by pfnav's
  # path metric on the exact map; collisions are counted against Xu5 itself.
  runs:
    dubins:
      # No curvature limit: |u1| <= 3, |u2| <= 3 lets the car slow down and turn on the
      # spot and reverse (u1 < 0), so its position paths have no curvature bound. A
      # Reeds-Shepp car with a small radius is the nearest OMPL model: its paths are at
      # most a few radii longer than the car's (0.05 m, 1/20 of Xu5's radius).
      state_space: reeds_shepp
      turning_radius: 0.05
    dubins_curvature:
      state_space: dubins     # forward only, as C |u2| <= u1 implies u1 >= 0
      turning_radius: null    # null: the run's program.curvature (0.25 m, curvature <= 4 /m)
  planners: [bitstar, rrtconnect]   # asymptotically optimal BIT*; RRT-Connect stops at its first path
  budgets: [1, 5]             # CPU seconds per start (process time, so machine load does not shrink it)
  seed: 12                    # OMPL's process-wide seed and the goal samples
  n_starts: null              # null: all of the run's simulation.n_trajectories starts
  metric_step: 0.01           # m; resampling step of the common metric int b ds
  ompl:
    check_step: 0.05          # m; motions are collision-checked at least this densely
    cost_step: 0.05           # m; the planner's objective samples b this densely along a motion
    cost_grid_spacing: 0.05   # m; b is bilinearly interpolated on this grid inside the planner
    sample_step: 0.01         # m; returned paths are sampled this densely (as the metric)
    n_goal_samples: 64        # seeded goal states in XT3 for planners that connect to the goal
    log_level: error
  figure:
    starts: [0, 1, 2, 3, 4]   # indices of the starts whose paths are drawn
    budget: 5                 # the OMPL budget drawn
  binding:                    # pfnav with the planning objective that binds (issue 21;
    # pfnav.experiments.dubins_binding): each run's own config (map, sets, starts, margin,
    # curvature) solved as pfnav plan solves its car, with the planning core's program keys
    # and feedback (pfnav.planning.methods.pipeline_defaults: the chain's program by policy
    # iteration at gamma_over_min x its smallest feasible gamma, the core's layers and, for
    # the forward-only car, loss budgets relative to the smallest-gamma point's; the value
    # feedback), then these keys and runs.<run>'s (the core's defaults are not restated)
    program:
      compare_unconstrained: false
    simulation: {}
    runs: {}                  # run -> {program: {...}, simulation: {...}}, merged last
    samples_per_rbf: 39       # snapshots per centre (Example 2: 100000 / 2592)
    # the pfnav_binding rows of figures/table_dubins_planners.csv: pfnav plan's 8 headings
    # (--headings); both runs meet issue 21's targets there (figures/table_dubins_convergence.csv:
    # at 36 x 36 x 16 the reversing car is 1.18 x BIT* 5 s, the forward-only one 0.97 x)
    table_shape: [36, 36, 8]
    convergence_shapes:       # figures/fig_dubins_convergence.png (x, y, heading centres)
      - [18, 18, 8]
      - [24, 24, 8]
      - [36, 36, 8]
      - [24, 24, 16]
      - [36, 36, 16]
    target: 1.15              # issue 21's ratio to BIT* 5 s, dashed in the figure

diffusion_accuracy:           # issue 22: the diffusion learned from noisy drive logs against s(x)^2 / 2
  # benchmarks/bench_diffusion.py (not in the workflow's default run); recorded in
  # docs/benchmarks.md. The scene, basis, drives and coverage policy are the experiment's;
  # each case replaces the log's noise (data.noise) by its noise model.
  experiment: dubins_logged
  seed: 22                    # drive starts, controls and noise draws
  bandwidth: 0.5              # estimator window / sigma (dubins_logged's chain has 0.5)
  interior_layers: 1          # compared: covered centres >= 1 grid layer inside every face
  n_transitions: [100000, 300000, 1000000]   # transitions per log (the chain has 300 000)
  cases:
    constant:
      noise: {kind: constant, s0: 0.1}
    terrain:                  # s = 0.05 on the smoothest ground, 0.2 on the roughest
      noise: {kind: terrain, s0: 0.05, s1: 0.15, window: 5, resolution: 201}

resources:                    # what a cluster scheduler reserves per job (profiles/)
  # One class per kind of job; every rule names its class (workflow/rules/*.smk).
  # mem_mb: resident memory in MB; runtime: wall-clock minutes on one 2-core node.
  light: {mem_mb: 1000, runtime: 5}        # figures, tables, notebooks
  stage: {mem_mb: 2000, runtime: 15}       # snapshots, operators, solves, closed loops
  heavy: {mem_mb: 6000, runtime: 60}       # the Dubins solves, the terrain planners
  timing: {mem_mb: 9000, runtime: 60}      # Table I timing runs (cvxpy child: 8 GB limit)
