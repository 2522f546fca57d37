# Shared building blocks of the config schema (referenced as defs.schema.yaml#/$defs/NAME).
$schema: "https://json-schema.org/draft/2020-12/schema"
$defs:
  seed: {type: integer, minimum: 0, description: "seed of a random draw"}
  positive: {type: number, exclusiveMinimum: 0}
  nonnegative: {type: number, minimum: 0}
  fraction: {type: number, minimum: 0, maximum: 1}
  positive_integer: {type: integer, minimum: 1}
  nonnegative_integer: {type: integer, minimum: 0}
  point2:
    type: array
    items: {type: number}
    minItems: 2
    maxItems: 2
  disc:
    type: object
    additionalProperties: false
    required: [centre, radius]
    properties:
      centre: {$ref: "#/$defs/point2"}
      radius: {$ref: "#/$defs/positive"}
      dims:
        type: array
        items: {type: integer, minimum: 0}
  solver: {type: string, enum: [CLARABEL, ECOS, SCS, MOSEK, OSQP]}
  intensity:
    description: "noise intensity (state units / sqrt(s)): a number or one per coordinate"
    oneOf: [{$ref: "#/$defs/nonnegative"}, {type: array, items: {$ref: "#/$defs/nonnegative"}, minItems: 1}]
  noise_model:
    description: >-
      process noise s(x) (pfnav.world.noise): kind constant, s = s0; kind terrain,
      s = s0 + s1 r(x) with r the terrain's normalised roughness in [0, 1] (the std of the
      surface over window x window cells of a resolution x resolution grid)
    oneOf:
      - type: object
        additionalProperties: false
        required: [kind, s0]
        properties:
          kind: {const: constant}
          s0: {$ref: "#/$defs/intensity"}
      - type: object
        additionalProperties: false
        required: [kind, s0, s1]
        properties:
          kind: {const: terrain}
          s0: {$ref: "#/$defs/intensity"}
          s1: {$ref: "#/$defs/intensity"}
          window: {type: integer, minimum: 2}
          resolution: {type: integer, minimum: 3}
  noise:
    description: "process noise: a constant intensity or a noise model"
    oneOf: [{$ref: "#/$defs/intensity"}, {$ref: "#/$defs/noise_model"}]
