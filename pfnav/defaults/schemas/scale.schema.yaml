# config key `scale`: the resolution sweep (pfnav.experiments.scale)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `scale`: the resolution sweep (pfnav.experiments.scale). Checked at its top level
  (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- maps
- backends
- sides
- sides_large
- samples_per_rbf
- seed
- bandwidth
- stencil
- program
- reference_solve
- fmm
- soundness
- n_trajectories
- refinement
properties:
  maps:
    description: 'see config.yaml: scale.maps'
  backends:
    description: 'see config.yaml: scale.backends'
  sides:
    description: 'see config.yaml: scale.sides'
  sides_large:
    description: 'see config.yaml: scale.sides_large'
  samples_per_rbf:
    description: 'see config.yaml: scale.samples_per_rbf'
  seed:
    description: 'see config.yaml: scale.seed'
  bandwidth:
    description: 'see config.yaml: scale.bandwidth'
  stencil:
    description: 'see config.yaml: scale.stencil'
  program:
    description: 'see config.yaml: scale.program (keys of pfnav.program.problem.build_problem and the
      scale-only gamma rules gamma_over_min, gamma_over_fmm)'
    type: object
    properties:
      gamma:
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      gamma_over_min:
        oneOf: [{type: "null"}, {type: number, exclusiveMinimum: 1}]
      gamma_over_fmm:
        oneOf: [{type: "null"}, {type: number, exclusiveMinimum: 1}]
      control_bound:
        oneOf:
          - {type: "null"}
          - {type: array, items: {$ref: "defs.schema.yaml#/$defs/positive"}, minItems: 1}
      speed_bound:
        description: "Euclidean bound L of |u|_2 <= L; null: none"
        oneOf: [{type: "null"}, {$ref: "defs.schema.yaml#/$defs/positive"}]
      boundary_layers: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
  reference_solve:
    description: 'see config.yaml: scale.reference_solve (the program again by a reference path on
      the small sides)'
    oneOf:
      - {type: "null"}
      - type: object
        additionalProperties: false
        required: [max_side, solver_options]
        properties:
          max_side: {type: integer, minimum: 2}
          solver: {type: string}
          solver_options: {type: object}
  fmm:
    description: 'see config.yaml: scale.fmm'
  soundness:
    description: 'see config.yaml: scale.soundness'
  n_trajectories:
    description: 'see config.yaml: scale.n_trajectories'
  refinement:
    description: 'see config.yaml: scale.refinement (pfnav.planning.refinement.RefinementSettings checks the values)'
    type: object
    additionalProperties: false
    required: [pairs, pairs_large]
    properties:
      pairs:
        type: array
        items: {type: array, items: {type: integer, minimum: 2}, minItems: 2, maxItems: 2}
      pairs_large:
        type: array
        items: {type: array, items: {type: integer, minimum: 2}, minItems: 2, maxItems: 2}
      density_fraction: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
      dilation_cells: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
      b_variation: {$ref: "defs.schema.yaml#/$defs/positive"}
      variation_reach_cells: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
      sprinkle_per_cell: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
