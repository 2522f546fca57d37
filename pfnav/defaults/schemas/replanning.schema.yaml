# config key `replanning`: driving into an unknown map (pfnav.experiments.replanning)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `replanning`: the suite''s worlds driven with a sensor radius, a
  prior b and a plan every period, against fast marching and the full-knowledge plan.'
type: object
additionalProperties: false
required: [seed_sets, sensor, period, horizon, t_max, vehicles, fast_marching, figure]
properties:
  seed_sets:
    description: seed set name -> suite vehicle -> [first seed, count]
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      minProperties: 1
      propertyNames: {$ref: "suite.schema.yaml#/$defs/vehicle_name"}
      additionalProperties:
        type: array
        prefixItems:
          - {type: integer, minimum: 0}
          - {type: integer, minimum: 1}
        minItems: 2
        maxItems: 2
  sensor:
    type: object
    additionalProperties: false
    required: [radius, prior, prior_values]
    properties:
      radius: {description: "sensor radius, m", type: number, minimum: 0}
      prior: {description: "which prior value the unseen cells take", enum: [optimistic, pessimistic]}
      prior_values:
        type: object
        additionalProperties: false
        required: [optimistic, pessimistic]
        properties:
          optimistic: {type: number, minimum: 0}
          pessimistic: {type: number, minimum: 0}
  period: {description: "T: seconds of driving between sensings", type: number, exclusiveMinimum: 0}
  horizon:
    description: "seconds of each plan's simulated closed loop (>= period); null: to the goal"
    type: [number, "null"]
    exclusiveMinimum: 0
  t_max: {description: "seconds of driving before a drive is given up", type: number, exclusiveMinimum: 0}
  vehicles:
    description: suite vehicle -> PlanSettings keys of its plans
    type: object
    minProperties: 1
    propertyNames: {$ref: "suite.schema.yaml#/$defs/vehicle_name"}
    additionalProperties:
      description: "keys of pfnav.planning.PlanSettings (checked again by PlanSettings.check)"
      type: object
      additionalProperties: false
      required: [vehicle]
      properties:
        n_rbf: {type: [integer, string]}
        budget: {type: number}
        sigma_factor: {type: number}
        cutoff: {type: number}
        samples_per_rbf: {type: integer}
        seed: {type: integer}
        dt: {type: number}
        regularization: {type: number}
        drop_tolerance: {type: number}
        gamma: {type: [number, string]}
        gamma_factor: {type: [number, string, "null"]}
        speed: {type: number}
        goal_radius: {type: [number, string, "null"]}
        start_radius: {type: [number, string, "null"]}
        sink_margin_spacings: {type: number}
        obstacle_margin_spacings: {type: number}
        boundary_layers: {type: integer}
        quadrature_per_spacing: {type: [number, string, "null"]}
        q_weight: {type: number}
        control_weight: {type: number}
        t_max_factor: {type: number}
        frame_size: {type: number}
        vehicle: {enum: [point, dubins]}
        operators: {type: [number, string, "null"]}
        solve_via: {type: string}
        feedback: {type: string}
        isotropic_speed: {type: boolean}
        yaw_rate: {type: number}
        turning_radius: {type: [number, string, "null"]}
        reverse: {type: boolean}
        n_headings: {type: integer}
        chain_bandwidth: {type: number}
        chain_stencil: {type: string}
        obstacle_layers: {type: integer}
        loss_budget: {type: number}
        loss_penalty: {type: number}
        solver: {type: string}
        map_quadrature: {type: string}
        baseline: {type: string}
        baseline_cells: {type: integer}
        baseline_process_cells: {type: integer}
  fast_marching:
    type: object
    additionalProperties: false
    required: [max_side, clearance_cells]
    properties:
      max_side: {type: integer, minimum: 2}
      clearance_cells: {description: "known obstacle cells grown by this many cell diagonals", type: number, minimum: 0}
  figure:
    type: object
    additionalProperties: false
    required: [seeds]
    properties:
      seeds:
        description: "suite vehicle -> the seed of the world the figure draws"
        type: object
        additionalProperties: false
        required: [single_integrator, dubins]
        properties:
          single_integrator: {type: integer, minimum: 0}
          dubins: {type: integer, minimum: 0}
