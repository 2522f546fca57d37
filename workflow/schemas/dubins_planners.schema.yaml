# config key `dubins_planners`: the OMPL comparison (pfnav.experiments.dubins_planners)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `dubins_planners`: the OMPL comparison (pfnav.experiments.dubins_planners). Checked
  at its top level (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- runs
- planners
- budgets
- seed
- n_starts
- metric_step
- ompl
- figure
properties:
  runs:
    description: 'see config.yaml: dubins_planners.runs'
  planners:
    description: 'see config.yaml: dubins_planners.planners'
  budgets:
    description: 'see config.yaml: dubins_planners.budgets'
  seed:
    description: 'see config.yaml: dubins_planners.seed'
  n_starts:
    description: 'see config.yaml: dubins_planners.n_starts'
  metric_step:
    description: 'see config.yaml: dubins_planners.metric_step'
  ompl:
    description: 'see config.yaml: dubins_planners.ompl'
  figure:
    description: 'see config.yaml: dubins_planners.figure'
