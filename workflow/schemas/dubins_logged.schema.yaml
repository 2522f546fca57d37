# config key `dubins_logged`: Example 2 from a drive log (pfnav.experiments.dubins_logged)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `dubins_logged`: Example 2 from a drive log (pfnav.experiments.dubins_logged).
  Checked at its top level (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- seed
- dynamics
- domain
- basis
- data
- operators
- sets
- terrain
- program
- simulation
properties:
  seed:
    description: 'see config.yaml: dubins_logged.seed'
  dynamics:
    description: 'see config.yaml: dubins_logged.dynamics'
  domain:
    description: 'see config.yaml: dubins_logged.domain'
  basis:
    description: 'see config.yaml: dubins_logged.basis'
  data:
    description: 'see config.yaml: dubins_logged.data'
  operators:
    description: 'see config.yaml: dubins_logged.operators'
  sets:
    description: 'see config.yaml: dubins_logged.sets'
  terrain:
    description: 'see config.yaml: dubins_logged.terrain'
  program:
    description: 'see config.yaml: dubins_logged.program'
  simulation:
    description: 'see config.yaml: dubins_logged.simulation'
