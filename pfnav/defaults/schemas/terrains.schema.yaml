# config key `terrains` (pfnav.experiments.terrains): one entry per scenario; the workflow's
# list of terrain scenarios is this section's keys.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
minProperties: 1
propertyNames: {pattern: "^[a-z][a-z0-9_]*$"}
additionalProperties: {$ref: "#/$defs/scenario"}
$defs:
  scenario:
    type: object
    additionalProperties: false
    required: [start, goal, paper]
    oneOf:
      - required: [file]
      - required: [source]
    properties:
      file: {type: string}
      source: {enum: [jacksboro]}
      kind: {enum: [traversability, elevation]}    # pfnav.maps.grids.KINDS
      orientation: {enum: [lower, upper, ij]}      # pfnav.maps.grids.ORIENTATIONS
      extent: {type: array, items: {type: number}, minItems: 4, maxItems: 4}
      normalise_max: {type: boolean}
      weights: {type: array, items: {$ref: "defs.schema.yaml#/$defs/nonnegative"}, minItems: 3, maxItems: 3}
      window: {type: integer, minimum: 1}
      start: {$ref: "defs.schema.yaml#/$defs/point2"}
      goal: {$ref: "defs.schema.yaml#/$defs/point2"}
      paper: {$ref: "#/$defs/paper"}
      authors: {$ref: "#/$defs/authors"}
  paper:   # pfnav.experiments.terrains.PlanSettings
    type: object
    additionalProperties: false
    properties:
      n_rbf: {type: integer, minimum: 4}
      sigma_factor: {$ref: "defs.schema.yaml#/$defs/positive"}
      cutoff: {$ref: "defs.schema.yaml#/$defs/positive"}
      samples_per_rbf: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
      seed: {$ref: "defs.schema.yaml#/$defs/seed"}
      dt: {$ref: "defs.schema.yaml#/$defs/positive"}
      regularization: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      drop_tolerance: {type: number, minimum: 0, exclusiveMaximum: 1}
      gamma:
        oneOf: [{const: auto}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      gamma_factor: {type: number, minimum: 1}
      speed: {$ref: "defs.schema.yaml#/$defs/positive"}
      goal_radius: {oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]}
      start_radius: {oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]}
      sink_margin_spacings: {type: number}
      obstacle_margin_spacings: {type: number}
      boundary_layers: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
      quadrature_per_spacing:
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive_integer"}]
      q_weight: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      control_weight: {$ref: "defs.schema.yaml#/$defs/positive"}
      t_max_factor: {$ref: "defs.schema.yaml#/$defs/positive"}
      frame_size: {$ref: "defs.schema.yaml#/$defs/positive"}
      solver: {$ref: "defs.schema.yaml#/$defs/solver"}
      operators: {enum: [upwind, ansdmd, nsdmd, edmd]}   # pfnav.learning.backends.BACKENDS
  authors:   # pfnav.experiments.terrains.AuthorsSettings
    type: object
    additionalProperties: false
    required: [dis]
    properties:
      dis: {$ref: "defs.schema.yaml#/$defs/positive"}
      n_samples: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
      sampling: {enum: [sobol, uniform]}
      dt: {$ref: "defs.schema.yaml#/$defs/positive"}
      seed: {$ref: "defs.schema.yaml#/$defs/seed"}
      control_bound: {$ref: "defs.schema.yaml#/$defs/positive"}
      h_value: {$ref: "defs.schema.yaml#/$defs/positive"}
      h_box: {$ref: "defs.schema.yaml#/$defs/positive"}
      weights: {type: array, items: {$ref: "defs.schema.yaml#/$defs/nonnegative"}, minItems: 3, maxItems: 3}
      regularization: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      drop_tolerance: {type: number, minimum: 0, exclusiveMaximum: 1}
      sim_dt: {$ref: "defs.schema.yaml#/$defs/positive"}
      t_max: {$ref: "defs.schema.yaml#/$defs/positive"}
      solver: {$ref: "defs.schema.yaml#/$defs/solver"}
