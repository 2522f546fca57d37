# config key `noise`: the noise sweep (pfnav.experiments.noise)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `noise`: the noise sweep (pfnav.experiments.noise). Checked at its top level
  (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- levels
- noise_seed
- planner
- examples
properties:
  levels:
    description: 'see config.yaml: noise.levels'
  noise_seed:
    description: 'see config.yaml: noise.noise_seed'
  planner:
    description: 'see config.yaml: noise.planner'
  examples:
    description: 'see config.yaml: noise.examples'
