# config key `dubins_planners`: the OMPL comparison (pfnav.experiments.dubins_planners)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `dubins_planners`: OMPL planners against pfnav on the Dubins runs
  (pfnav.experiments.dubins_planners, pfnav.baselines.ompl_planners).'
type: object
additionalProperties: false
required: [runs, planners, budgets, seed, n_starts, metric_step, ompl, figure, binding]
properties:
  runs:
    description: Dubins experiment (pfnav.workflow.names.DUBINS_RUNS) -> OMPL's car
    type: object
    minProperties: 1
    propertyNames: {enum: [dubins, dubins_curvature]}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [state_space]
      properties:
        state_space: {enum: [dubins, reeds_shepp]}   # pfnav.baselines.ompl_planners.STATE_SPACES
        turning_radius:
          description: "null: the experiment's program.curvature"
          oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
  planners:
    type: array
    items: {enum: [bitstar, rrtstar, informed_rrtstar, prmstar, rrtconnect, rrt]}   # PLANNERS
    minItems: 1
    uniqueItems: true
  budgets:
    description: planning budgets (seconds)
    type: array
    items: {$ref: "defs.schema.yaml#/$defs/positive"}
    minItems: 1
  seed: {$ref: "defs.schema.yaml#/$defs/seed"}
  n_starts:
    description: "plan from the first n starts only; null: every start"
    oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive_integer"}]
  metric_step: {$ref: "defs.schema.yaml#/$defs/positive"}
  ompl:
    type: object
    additionalProperties: false
    required: [check_step, cost_step, cost_grid_spacing, sample_step, n_goal_samples]
    properties:
      check_step: {$ref: "defs.schema.yaml#/$defs/positive"}
      cost_step: {$ref: "defs.schema.yaml#/$defs/positive"}
      cost_grid_spacing: {$ref: "defs.schema.yaml#/$defs/positive"}
      sample_step: {$ref: "defs.schema.yaml#/$defs/positive"}
      n_goal_samples: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
      log_level: {enum: [error, warn, info, none]}
  figure:
    type: object
    additionalProperties: false
    required: [starts, budget]
    properties:
      starts:
        description: indices of the starts drawn in the figure
        type: array
        items: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
        minItems: 1
      budget: {$ref: "defs.schema.yaml#/$defs/positive"}
  binding:
    description: pfnav with the planning objective that binds (pfnav.experiments.dubins_binding)
    type: object
    additionalProperties: false
    required: [program, simulation, runs, samples_per_rbf, table_shape, convergence_shapes, target]
    properties:
      program: {type: object}
      simulation: {type: object}
      runs:
        type: object
        propertyNames: {enum: [dubins, dubins_curvature]}
        additionalProperties:
          type: object
          additionalProperties: false
          properties:
            program: {type: object}
            simulation: {type: object}
      samples_per_rbf: {$ref: "defs.schema.yaml#/$defs/positive"}
      table_shape: {$ref: "#/$defs/basis_shape"}
      convergence_shapes:
        type: array
        items: {$ref: "#/$defs/basis_shape"}
        minItems: 1
      target: {$ref: "defs.schema.yaml#/$defs/positive"}
$defs:
  basis_shape:
    description: RBF centres per axis (x, y, heading)
    type: array
    items: {type: integer, minimum: 2}
    minItems: 3
    maxItems: 3
