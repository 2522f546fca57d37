# A local stand-in for a cluster: every job is submitted through the cluster-generic
# executor (snakemake-executor-plugin-cluster-generic, pinned in environment/) to
# submit.sh, which runs it as its own background process with the job's resources in its
# log. Tested by tests/workflow/test_profiles.py:
#   snakemake --profile profiles/local-cluster <targets>
executor: cluster-generic
cluster-generic-submit-cmd: "profiles/local-cluster/submit.sh {resources.mem_mb} {resources.runtime} {threads}"
jobs: 2
cores: 2                     # the Table I timing jobs claim threads: workflow.cores
latency-wait: 5
retries: 0
