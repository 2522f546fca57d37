# config key `suite`: the seeded random-scenario suite (pfnav.scenarios, pfnav.experiments.suite)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `suite`: the seeded random-scenario suite (pfnav.scenarios, pfnav.experiments.suite).
  Checked at its top level (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- seed_sets
- default_backend
- seed_set_backends
- world
- soundness
- vehicles
- backends
properties:
  seed_sets:
    description: 'see config.yaml: suite.seed_sets'
  default_backend:
    description: 'see config.yaml: suite.default_backend'
  seed_set_backends:
    description: 'see config.yaml: suite.seed_set_backends'
  world:
    description: 'see config.yaml: suite.world'
  soundness:
    description: 'see config.yaml: suite.soundness'
  vehicles:
    description: 'see config.yaml: suite.vehicles'
  backends:
    description: 'see config.yaml: suite.backends'
