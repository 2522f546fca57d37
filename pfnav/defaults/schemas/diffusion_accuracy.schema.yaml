# config key `diffusion_accuracy`: the learned diffusion against the true one (pfnav.experiments.diffusion_accuracy)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `diffusion_accuracy`: the diffusion learned back per centre from noisy drive
  logs (pfnav.learning.data.diffusion_from_transitions) against the true s(x)^2 / 2 of each noise model.'
type: object
additionalProperties: false
required: [experiment, seed, interior_layers, n_transitions, cases]
properties:
  experiment:
    description: a drive-log experiment (its data, basis, operators.min_samples are used)
    type: string
  seed: {$ref: "defs.schema.yaml#/$defs/seed"}
  bandwidth: {type: number, exclusiveMinimum: 0, maximum: 1}
  interior_layers: {$ref: "defs.schema.yaml#/$defs/nonnegative_integer"}
  n_transitions:
    type: array
    items: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
    minItems: 1
  cases:
    description: case name -> its noise model
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [noise]
      properties:
        noise: {$ref: "defs.schema.yaml#/$defs/noise"}
