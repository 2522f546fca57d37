# config key `scale`: the resolution sweep (pfnav.experiments.scale)
$schema: https://json-schema.org/draft/2020-12/schema
description: 'config key `scale`: the resolution sweep (pfnav.experiments.scale). Checked at its top level
  (unknown or missing keys); the module reading each key checks its value.'
type: object
additionalProperties: false
required:
- maps
- backends
- start
- sides
- sides_large
- samples_per_rbf
- seed
- bandwidth
- stencil
- program
- n_trajectories
- fmm_grid_spacing
properties:
  maps:
    description: 'see config.yaml: scale.maps'
  backends:
    description: 'see config.yaml: scale.backends'
  start:
    description: 'see config.yaml: scale.start'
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
    description: 'see config.yaml: scale.program'
  n_trajectories:
    description: 'see config.yaml: scale.n_trajectories'
  fmm_grid_spacing:
    description: 'see config.yaml: scale.fmm_grid_spacing'
