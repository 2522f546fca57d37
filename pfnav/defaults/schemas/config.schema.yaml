# Schema of config/config.yaml (JSON Schema 2020-12 written in YAML). Checked before any job
# by the Snakefile (snakemake.utils.validate) and by pfnav.workflow.config_schema.validate_config.
#
# One schema file per kind of section. To add an experiment: write its schema file here
# (a generic-pipeline experiment can reuse closed_experiment.schema.yaml, or $ref
# experiment.schema.yaml with unevaluatedProperties: false to add keys) and add one line
# under `properties`. Unknown top-level sections are rejected.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
additionalProperties: false
properties:
  single_integrator: {$ref: closed_experiment.schema.yaml}
  astar: {$ref: astar.schema.yaml}
  nsdmd_timing: {$ref: nsdmd_timing.schema.yaml}
  terrains: {$ref: terrains.schema.yaml}
  dubins: {$ref: closed_experiment.schema.yaml}
  dubins_curvature: {$ref: closed_experiment.schema.yaml}
  resources: {$ref: resources.schema.yaml}
  backend_comparison: {$ref: backend_comparison.schema.yaml}
  suite: {$ref: suite.schema.yaml}
  suite_cli: {$ref: suite_cli.schema.yaml}
  replanning: {$ref: replanning.schema.yaml}
  scale: {$ref: scale.schema.yaml}
  noise: {$ref: noise.schema.yaml}
  dubins_planners: {$ref: dubins_planners.schema.yaml}
  dubins_logged: {$ref: dubins_logged.schema.yaml}
  diffusion_accuracy: {$ref: diffusion_accuracy.schema.yaml}
