# config key `backend_comparison`: every backend on every pipeline experiment (pfnav.experiments.backend_comparison)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `backend_comparison`: every backend on every pipeline experiment (pfnav.experiments.backend_comparison).
  Each backend replaces the experiment''s `operators` and overrides keys of its `program`.'
type: object
additionalProperties: false
required: [experiments, backends]
properties:
  experiments:
    description: names of the pipeline experiments to run every backend on
    type: array
    items: {type: string}
    minItems: 1
    uniqueItems: true
  backends:
    description: backend name -> its operators (replacing the experiment's) and program overrides
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [operators]
      properties:
        operators: {$ref: "experiment.schema.yaml#/properties/operators"}
        program: {$ref: "experiment.schema.yaml#/properties/program"}
  full_only:
    description: experiment -> backends whose pair only the target backends_full runs
      (figures/table_backends.csv); figures/table_backends_quick.csv leaves them out
    type: object
    additionalProperties:
      type: array
      items: {type: string}
      uniqueItems: true
