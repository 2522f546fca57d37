# config key `suite`: the seeded random-scenario suite (pfnav.workflow.random_scenarios, pfnav.experiments.suite)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `suite`: the seeded random-scenario suite (pfnav.workflow.random_scenarios, pfnav.experiments.suite).
  A scenario is drawn from `world` by its seed, planned with a vehicle''s settings and a backend.'
type: object
additionalProperties: false
required: [seed_sets, default_backend, seed_set_backends, world, soundness, vehicles, backends]
$defs:
  interval:
    description: "[low, high] of a uniform draw"
    type: array
    prefixItems: [{type: number}, {type: number}]
    minItems: 2
    maxItems: 2
  vehicle_name: {enum: [single_integrator, dubins]}   # pfnav.workflow.random_scenarios.VEHICLES
  vehicle:
    type: object
    additionalProperties: false
    required: [basis, data, program, simulation]
    properties:
      basis: {$ref: "experiment.schema.yaml#/properties/basis"}
      data:
        type: object
        additionalProperties: false
        required: [samples_per_rbf, dt]
        properties:
          samples_per_rbf: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
          dt: {$ref: "defs.schema.yaml#/$defs/positive"}
          sampling: {$ref: "experiment.schema.yaml#/properties/data/properties/sampling"}
          noise: {$ref: "experiment.schema.yaml#/properties/data/properties/noise"}
      program:
        description: an experiment's program with the margins in basis spacings
        type: object
        additionalProperties: false
        required: [obstacle_margin_spacings, sink_margin_spacings]
        properties:
          obstacle_margin_spacings: {type: number}
          sink_margin_spacings: {type: number}
          gamma: {$ref: "experiment.schema.yaml#/properties/program/properties/gamma"}
          control_bound: {$ref: "experiment.schema.yaml#/properties/program/properties/control_bound"}
          control_weight: {$ref: "experiment.schema.yaml#/properties/program/properties/control_weight"}
          q_weight: {$ref: "experiment.schema.yaml#/properties/program/properties/q_weight"}
          boundary_layers: {$ref: "experiment.schema.yaml#/properties/program/properties/boundary_layers"}
          obstacle_layers: {$ref: "experiment.schema.yaml#/properties/program/properties/obstacle_layers"}
          quadrature_per_spacing: {$ref: "experiment.schema.yaml#/properties/program/properties/quadrature_per_spacing"}
          curvature: {$ref: "experiment.schema.yaml#/properties/program/properties/curvature"}
          unit_cost_weights: {$ref: "experiment.schema.yaml#/properties/program/properties/unit_cost_weights"}
          compare_unconstrained: {$ref: "experiment.schema.yaml#/properties/program/properties/compare_unconstrained"}
          initial_fit: {$ref: "experiment.schema.yaml#/properties/program/properties/initial_fit"}
          collision_budget: {$ref: "experiment.schema.yaml#/properties/program/properties/collision_budget"}
          leak_budget: {$ref: "experiment.schema.yaml#/properties/program/properties/leak_budget"}
          loss_penalty: {$ref: "experiment.schema.yaml#/properties/program/properties/loss_penalty"}
          solver: {$ref: "experiment.schema.yaml#/properties/program/properties/solver"}
          solver_options: {$ref: "experiment.schema.yaml#/properties/program/properties/solver_options"}
      simulation:
        description: an experiment's simulation; its seed is drawn from the scenario's
        type: object
        additionalProperties: false
        required: [n_trajectories, dt, t_max]
        properties:
          n_trajectories: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
          dt: {$ref: "defs.schema.yaml#/$defs/positive"}
          t_max: {$ref: "defs.schema.yaml#/$defs/positive"}
          feedback: {$ref: "experiment.schema.yaml#/properties/simulation/properties/feedback"}
          noise: {$ref: "experiment.schema.yaml#/properties/simulation/properties/noise"}
          noise_seed: {$ref: "experiment.schema.yaml#/properties/simulation/properties/noise_seed"}
properties:
  seed_sets:
    description: "seed-set name -> vehicle -> [first seed, number of seeds]"
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      minProperties: 1
      propertyNames: {$ref: "#/$defs/vehicle_name"}
      additionalProperties:
        type: array
        prefixItems:
          - {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
          - {$ref: "defs.schema.yaml#/$defs/positive_integer"}
        minItems: 2
        maxItems: 2
  default_backend:
    description: a key of suite.backends
    type: string
  seed_set_backends:
    description: "seed-set name -> the backends it runs (default: every backend)"
    type: object
    additionalProperties:
      type: array
      items: {type: string}
      minItems: 1
      uniqueItems: true
  world:
    description: the random world (pfnav.workflow.random_scenarios.draw_world)
    type: object
    additionalProperties: false
    required: [extent, terrain, obstacles, start_radius, target_radius, min_separation,
      clearance_spacings, max_draws]
    properties:
      extent:
        description: "[x1_min, x1_max, x2_min, x2_max]"
        type: array
        items: {type: number}
        minItems: 4
        maxItems: 4
      terrain:
        type: object
        additionalProperties: false
        required: [grid_shape, n_hills, height, width, centre_margin, zero_on_target_blend]
        properties:
          grid_shape:
            type: array
            items: {type: integer, minimum: 2}
            minItems: 2
            maxItems: 2
          n_hills:
            type: array
            prefixItems:
              - {$ref: "defs.schema.yaml#/$defs/positive_integer"}
              - {$ref: "defs.schema.yaml#/$defs/positive_integer"}
            minItems: 2
            maxItems: 2
          height: {$ref: "#/$defs/interval"}
          width:
            type: array
            prefixItems:
              - {$ref: "defs.schema.yaml#/$defs/positive"}
              - {$ref: "defs.schema.yaml#/$defs/positive"}
            minItems: 2
            maxItems: 2
          centre_margin: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
          zero_on_target_blend: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      obstacles:
        type: object
        additionalProperties: false
        required: [count, radius]
        properties:
          count:
            type: array
            prefixItems:
              - {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
              - {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
            minItems: 2
            maxItems: 2
          radius:
            type: array
            prefixItems:
              - {$ref: "defs.schema.yaml#/$defs/positive"}
              - {$ref: "defs.schema.yaml#/$defs/positive"}
            minItems: 2
            maxItems: 2
      start_radius: {$ref: "defs.schema.yaml#/$defs/positive"}
      target_radius: {$ref: "defs.schema.yaml#/$defs/positive"}
      min_separation: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      clearance_spacings: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      max_draws: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
  soundness:
    description: the fast-marching lower bound of each scenario (pfnav.program.soundness)
    type: object
    additionalProperties: false
    required: [cells, grid_error_spacings, h0_samples]
    properties:
      cells:
        description: grid cells per axis, or [n1, n2]
        oneOf:
          - {type: integer, minimum: 3}
          - {type: array, items: {type: integer, minimum: 3}, minItems: 2, maxItems: 2}
      grid_error_spacings: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      h0_samples: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
  vehicles:
    description: vehicle -> its basis, data, program and simulation settings
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/vehicle_name"}
    additionalProperties: {$ref: "#/$defs/vehicle"}
  backends:
    description: backend name -> its operators and program overrides
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [operators]
      properties:
        operators: {$ref: "experiment.schema.yaml#/properties/operators"}
        program: {$ref: "experiment.schema.yaml#/properties/program"}
        vehicles:
          description: vehicle name -> program and simulation keys for that vehicle only
          type: object
          propertyNames: {$ref: "#/$defs/vehicle_name"}
          additionalProperties:
            type: object
            additionalProperties: false
            properties:
              planning_core:
                description: "true: the planning core's program keys and feedback for this vehicle first (pfnav.planning.methods.pipeline_defaults), then program and simulation"
                type: boolean
              program: {$ref: "experiment.schema.yaml#/properties/program"}
              simulation:
                type: object
                additionalProperties: false
                properties:
                  feedback: {$ref: "experiment.schema.yaml#/properties/simulation/properties/feedback"}
