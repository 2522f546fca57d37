# config key `noise`: the noise sweep (pfnav.experiments.noise)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `noise`: the noise sweep (pfnav.experiments.noise): the density feedback and a
  path follower on the same Examples under process noise of each level.'
type: object
additionalProperties: false
required: [levels, noise_seed, collision_probability, terrain, planner, examples]
properties:
  levels:
    description: process-noise levels s (state units / sqrt(s))
    type: array
    items: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
    minItems: 1
  noise_seed: {$ref: "defs.schema.yaml#/$defs/seed"}
  collision_probability:
    description: epsilon of the budgeted noise-aware plan, P(hit) <= epsilon
    $ref: "defs.schema.yaml#/$defs/fraction"
  terrain:
    description: terrain-dependent noise cases s(x) = s0 + s1 r(x) (pfnav.world.noise.TerrainNoise)
    type: array
    items:
      type: object
      additionalProperties: false
      required: [s0, s1]
      properties:
        s0: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
        s1: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
  planner:
    description: the grid planner whose paths the follower tracks
    type: object
    additionalProperties: false
    required: [grid_spacing, obstacle_clearance, b_floor]
    properties:
      grid_spacing: {$ref: "defs.schema.yaml#/$defs/positive"}
      obstacle_clearance: {$ref: "defs.schema.yaml#/$defs/nonnegative"}
      b_floor: {$ref: "defs.schema.yaml#/$defs/positive"}
  examples:
    description: pipeline experiment name -> the runs of the sweep on it
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [n_trajectories, t_max, follower, noise_aware]
      properties:
        n_trajectories: {$ref: "defs.schema.yaml#/$defs/positive_integer"}
        t_max: {$ref: "defs.schema.yaml#/$defs/positive"}
        follower:
          description: pure pursuit (pfnav.control.followers)
          type: object
          additionalProperties: false
          required: [lookahead, speed]
          properties:
            lookahead: {$ref: "defs.schema.yaml#/$defs/positive"}
            speed: {$ref: "defs.schema.yaml#/$defs/positive"}
            turn_bound: {$ref: "defs.schema.yaml#/$defs/positive"}
            min_speed_fraction: {$ref: "defs.schema.yaml#/$defs/fraction"}
        noise_aware:
          description: the noise-aware plans (pfnav.experiments.noise)
          type: object
          additionalProperties: false
          required: [operators, program, feedback]
          properties:
            operators:
              description: the chain learned from the example's snapshots
              $ref: "experiment.schema.yaml#/properties/operators"
            program:
              description: settings that replace the example's program settings (any program key)
              $ref: "experiment.schema.yaml#/properties/program"
            feedback: {$ref: "experiment.schema.yaml#/properties/simulation/properties/feedback"}
