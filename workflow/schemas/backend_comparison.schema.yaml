# config key `backend_comparison`: every backend on every pipeline experiment (pfnav.experiments.backends)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `backend_comparison`: every backend on every pipeline experiment (pfnav.experiments.backends).
  Checked at its top level (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- experiments
- backends
properties:
  experiments:
    description: 'see config.yaml: backend_comparison.experiments'
  backends:
    description: 'see config.yaml: backend_comparison.backends'
