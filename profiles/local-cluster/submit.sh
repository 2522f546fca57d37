#!/usr/bin/env bash
# Submit script of the local stand-in profile: submit.sh MEM_MB RUNTIME_MIN THREADS JOBSCRIPT
# Runs JOBSCRIPT as its own process (detached, like a queued job), stopped after its
# declared runtime, with stdout/stderr in .snakemake/local-cluster/<id>.log; prints the id
# that Snakemake tracks. The job script itself reports success or failure to Snakemake.
set -euo pipefail
if [ "$#" -ne 4 ]; then
    echo "usage: submit.sh MEM_MB RUNTIME_MIN THREADS JOBSCRIPT (got $# arguments)" >&2
    exit 2
fi
mem_mb=$1 runtime=$2 threads=$3 jobscript=$4
logdir=.snakemake/local-cluster
mkdir -p "$logdir"
id="job$(date +%s%N)"
{
    echo "submitted $jobscript: mem_mb=$mem_mb runtime=${runtime}min threads=$threads"
} >"$logdir/$id.log"
nohup timeout "${runtime}m" bash "$jobscript" >>"$logdir/$id.log" 2>&1 </dev/null &
echo "$id"
