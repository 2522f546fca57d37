# Run the workflow on a SLURM cluster:  snakemake --profile profiles/slurm
# (snakemake-executor-plugin-slurm, pinned in environment/). Every rule declares
# resources mem_mb and runtime (config key `resources`, classes light/stage/heavy/timing);
# the plugin maps them to sbatch --mem and --time, and threads to --cpus-per-task (the
# Table I timing jobs claim threads: workflow.cores, so set --cores to the node size).
executor: slurm
jobs: 20                     # jobs in the queue at once
cores: 2                     # cores per node: the timing jobs' threads
latency-wait: 60             # shared file systems lag
retries: 0                   # a failed stage is an error, not bad luck
default-resources:
  slurm_partition: ""        # site-specific: set yours (or pass --default-resources)
  slurm_account: ""          # site-specific
  mem_mb: 2000               # only for a rule without resources (there is none)
  runtime: 15
