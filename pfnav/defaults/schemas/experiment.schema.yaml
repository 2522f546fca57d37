# One experiment of the generic pipeline (pfnav.workflow.pipeline, pfnav.workflow.scenario): snapshots ->
# operators -> solution -> simulation. Open at the top level so that an experiment with
# extra sections (astar: comparison) can extend it; closed_experiment.schema.yaml closes it.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
required: [seed, dynamics, domain, basis, data, operators, sets, terrain, program, simulation]
properties:
  seed: {$ref: "defs.schema.yaml#/$defs/seed"}
  dynamics:
    type: object
    additionalProperties: false
    required: [kind]
    properties:
      kind: {enum: [single_integrator, dubins]}   # pfnav.world.dynamics.DYNAMICS
  domain:
    type: object
    additionalProperties: false
    required: [lower, upper]
    properties:
      lower: {type: array, items: {type: number}, minItems: 2}
      upper: {type: array, items: {type: number}, minItems: 2}
      periodic: {type: array, items: {type: integer, minimum: 0}}
  basis:
    type: object
    additionalProperties: false
    required: [shape]
    properties:
      shape: {type: array, items: {type: integer, minimum: 2}, minItems: 2}
      sigma_factor: {$ref: "defs.schema.yaml#/$defs/positive"}
      cutoff: {$ref: "defs.schema.yaml#/$defs/positive"}
  data:
    type: object
    additionalProperties: false
    required: [n_samples, dt]
    properties:
      n_samples: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
      dt: {$ref: "defs.schema.yaml#/$defs/positive"}
      sampling: {enum: [sobol, uniform]}
      noise:
        description: "process noise s (state units / sqrt(s)), scalar, per coordinate or a noise model"
        $ref: "defs.schema.yaml#/$defs/noise"
  operators:
    type: object
    additionalProperties: false
    required: [method]
    properties:
      method: {enum: [edmd, ansdmd, nsdmd, upwind]}   # pfnav.learning.operators.METHODS + pfnav.learning.markov
      regularization: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      drop_tolerance: {type: number, minimum: 0, exclusiveMaximum: 1}
      bandwidth: {$ref: "defs.schema.yaml#/$defs/positive"}           # upwind only
      stencil: {enum: [axis, diagonal]}                                # upwind only
      form: {enum: [moment, coefficient]}                              # Galerkin only
  sets:
    type: object
    additionalProperties: false
    required: [initial, target]
    properties:
      initial:
        type: array
        items: {$ref: "defs.schema.yaml#/$defs/disc"}
        minItems: 1
      target: {$ref: "defs.schema.yaml#/$defs/disc"}
      obstacles:
        type: array
        items: {$ref: "defs.schema.yaml#/$defs/disc"}
  terrain:
    type: object
    additionalProperties: false
    required: [kind]
    allOf:
      - if: {properties: {kind: {const: gaussian_hills}}}
        then: {required: [hills]}
      - if: {properties: {kind: {const: grid_file}}}
        then: {required: [path]}
    properties:
      kind: {enum: [gaussian_hills, grid_file, jacksboro_dem, gridded_hills]}   # pfnav.workflow.scenario.TERRAINS
      # grid_file / jacksboro_dem (pfnav.maps.grids)
      path: {type: string}
      grid_kind: {enum: [traversability, elevation]}
      extent: {type: array, items: {type: number}, minItems: 4, maxItems: 4}
      orientation: {enum: [lower, upper, ij]}
      weights: {type: array, items: {$ref: "defs.schema.yaml#/$defs/nonnegative"}, minItems: 3, maxItems: 3}
      window: {type: integer, minimum: 1}
      normalise_max: {type: boolean}
      # gaussian_hills
      hills:
        type: array
        items:
          type: object
          additionalProperties: false
          required: [centre, height, width]
          properties:
            centre: {$ref: "defs.schema.yaml#/$defs/point2"}
            height: {type: number}
            width: {$ref: "defs.schema.yaml#/$defs/positive"}
      zero_on_target_blend:
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/nonnegative"}]
  program:
    type: object
    additionalProperties: false
    properties:
      gamma:
        description: "budget of E[int b dt]; null: no traversability constraint"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      gamma_over_min:
        description: "gamma = this x the program's smallest feasible gamma (pfnav.program.budget; not with gamma); null: off"
        oneOf: [{type: "null"}, {type: number, minimum: 1}]
      loss_budget_over_min:
        description: "collision and leak budgets this fraction of the mass above the smallest-gamma point's losses (pfnav.program.budget.relative_loss_budgets: the forward-only car on policy iteration, as pfnav plan's); null: the budgets as given"
        oneOf: [{type: "null"}, {type: number, minimum: 0, maximum: 1}]
      traversability_per:     # upwind car only (pfnav.program.gamma_row)
        description: "what the gamma row charges: time (E[int b dt], the paper's) or distance (E[int b ds] / reference_speed + time_weight E[int b dt])"
        enum: [time, distance]
      reference_speed:
        description: "v_ref of traversability_per distance (m/s); null: the speed's control_bound"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      time_weight:
        description: "charge per unit time beside the charge per distance (traversability_per distance; keeps turning on the spot from being free)"
        $ref: "defs.schema.yaml#/$defs/nonnegative"
      control_bound:
        oneOf:
          - {type: "null"}
          - {type: array, items: {$ref: "defs.schema.yaml#/$defs/positive"}, minItems: 1}
      control_weight:
        type: array
        items: {$ref: "defs.schema.yaml#/$defs/positive"}
        minItems: 1
      speed_bound:
        description: "Euclidean bound L of |u|_2 <= L (planar speed of the single integrator); null: none"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      q_weight: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      obstacle_margin: {type: number}
      sink_margin: {type: number}
      boundary_layers: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
      obstacle_layers: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}   # upwind only
      quadrature_per_spacing: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
      curvature:
        description: "turning radius C of C |u2| <= u1; null: no curvature constraint"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      unit_cost_weights: {type: boolean}
      compare_unconstrained: {type: boolean}
      initial_fit: {enum: [projection, nonnegative, null]}   # Galerkin only; null: the backend's
      collision_budget: {$ref: "defs.schema.yaml#/$defs/fraction"}   # upwind only
      leak_budget: {$ref: "defs.schema.yaml#/$defs/fraction"}        # upwind only
      loss_penalty: {$ref: "defs.schema.yaml#/$defs/nonnegative"}    # upwind only
      noise:                  # upwind only: the diffusion of s in the program (pfnav.learning.diffusion)
        description: "process noise s the program plans for (state units / sqrt(s)), scalar or per coordinate; null: none"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/nonnegative"}, {type: array, items: {$ref: "defs.schema.yaml#/$defs/nonnegative"}}]
      diffusion:              # upwind only: D = s^2 / 2 given directly (at most one of noise, diffusion)
        description: "diffusion coefficient D (state units^2 / s), scalar or per coordinate; null: none"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/nonnegative"}, {type: array, items: {$ref: "defs.schema.yaml#/$defs/nonnegative"}}]
      solver: {$ref: "defs.schema.yaml#/$defs/solver"}
      solver_options: {type: object}
  simulation:
    type: object
    additionalProperties: false
    required: [n_trajectories, seed, dt, t_max]
    properties:
      n_trajectories: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
      seed: {$ref: "defs.schema.yaml#/$defs/seed"}
      dt: {$ref: "defs.schema.yaml#/$defs/positive"}
      t_max: {$ref: "defs.schema.yaml#/$defs/positive"}
      feedback: {enum: [ratio, coefficient, value, policy, auto]}   # pfnav.control.feedback.FEEDBACKS
      noise:
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/noise"}]
      noise_seed: {oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/seed"}]}
  scene_from:
    description: >-
      name of another experiment whose snapshots and operators this one reuses (the
      scene keys, pipeline.STAGE_KEYS["operators"], must then be equal)
    type: string
