#!/usr/bin/env bash
# Mutation run (mutmut 3) over one core module, restricted to the fast unit tests that
# exercise it. Reproduces the record in docs/mutation.md; never part of the default tests.
#
#   tools/run_mutation.sh MODULE [MUTANT_GLOB ...]
#
# MODULE is one of: simulate feedback program markov soundness conic path_metrics.
# MUTATION_NAMES_FILE=f reruns the mutants named in f (one per line, e.g. survivors.txt).
# MUTATION_SAMPLE=k keeps every k-th mutant of the selection (a sample, for big modules).
# MUTATION_BASELINE=1 leaves the mutation-kill tests out (-m "not mutation_kill": the survivors
# before they existed).
# MUTANT_GLOB restricts the run to some mutants (mutmut names them
# pfnav.<package>.<module>.x_<function>__mutmut_<n>, methods
# pfnav.<package>.<module>.xǁ<Class>ǁ<method>__mutmut_<n>);
# for program and markov the record uses the defaults listed below (the functions of the
# brief, not the whole file).
#
# The run happens in a scratch copy of the tracked files ($MUTATION_DIR, default
# /tmp/pfnav-mutation/MODULE) so the worktree never gets a mutants/ folder. It runs under
# `nice` with one worker (the machine is shared); the survivors are printed at the end and
# written to $MUTATION_DIR/survivors.txt. Needs mutmut (pip install -e ".[dev]").
set -euo pipefail

module="${1:?usage: tools/run_mutation.sh MODULE [MUTANT_GLOB ...]}"
shift
root="$(cd "$(dirname "$0")/.." && pwd)"
work="${MUTATION_DIR:-/tmp/pfnav-mutation/$module}"

# per module: its file and the fast unit tests that call it (the module's mutation-kill tests
# live in those test files, marked mutation_kill)
case "$module" in
simulate)
    source=pfnav/control/simulate.py
    tests='"tests/control/test_closed_loop.py"'
    default_glob=() ;;
feedback)
    source=pfnav/control/feedback.py
    tests='"tests/control/test_closed_loop.py", "tests/program/test_program.py"'
    default_glob=() ;;
program)
    source=pfnav/program/problem.py
    tests='"tests/program/test_program.py"'
    default_glob=("pfnav.program.problem.x_constraints__mutmut_*" "pfnav.program.problem.x_enforce_pointwise__mutmut_*"
        "pfnav.program.problem.x_read_solution__mutmut_*") ;;
markov)
    source=pfnav/learning/markov.py
    tests='"tests/learning/test_markov_chain.py"'
    default_glob=("pfnav.learning.markov.x_upwind_generator__mutmut_*" "pfnav.learning.markov.x_face_outflow__mutmut_*") ;;
soundness)
    source=pfnav/program/soundness.py
    tests='"tests/program/test_soundness.py"'
    # check_scenario (glue that runs a whole scenario per test) is left out: too slow
    default_glob=("*GeodesicField*" "*x__grid_cells__*" "*x_geodesic_distance__*" "*x_max_speed__*"
        "*x_max_speed_rule__*" "*x_lower_bound__*" "*x_soundness_report__*" "*x_cost_ratio_fmm__*") ;;
conic)
    source=pfnav/program/conic.py
    tests='"tests/program/test_conic.py"'
    default_glob=() ;;
path_metrics)
    source=pfnav/baselines/path_metrics.py
    tests='"tests/baselines/test_path_metrics.py"'
    default_glob=() ;;
*)
    echo "unknown module '$module'; expected one of: simulate feedback program markov soundness conic path_metrics" >&2
    exit 2 ;;
esac
if [ -n "${MUTATION_BASELINE:-}" ]; then
    tests="$tests"', "-m", "not slow and not mutation_kill"'
else
    tests="$tests"', "-m", "not slow"'
fi
globs=("$@")
if [ ${#globs[@]} -eq 0 ] && [ ${#default_glob[@]} -gt 0 ]; then
    globs=("${default_glob[@]}")
fi

names_given=""
if [ -n "${MUTATION_NAMES_FILE:-}" ]; then  # read before the scratch folder is replaced
    names_given="$(grep -v ': killed' "$MUTATION_NAMES_FILE" | awk '{print $1}' | tr -d ':')"
fi
rm -rf "$work"
mkdir -p "$work"
(cd "$root" && git ls-files -z | xargs -0 tar cf - 2>/dev/null) | tar xf - -C "$work"
# the tests of the worktree (possibly uncommitted) are the ones to measure
(cd "$root" && find tests -name '*.py' -print0 | xargs -0 tar cf -) | tar xf - -C "$work"
cd "$work"
# replace the project's pytest options (nbval, notebooks) by a plain unit-test run
python - "$source" "$tests" <<'EOF'
import re, sys
import os
source, tests = sys.argv[1], sys.argv[2]
# a test file not (yet) there is left out, so a baseline runs before the kill tests exist
tests = ", ".join(
    a for a in (s.strip() for s in tests.split(","))
    if not a.startswith('"tests/') or os.path.exists(a.strip('"'))
)
text = open("pyproject.toml").read()
text = re.sub(r'addopts = ".*"\n', 'addopts = "-p no:cacheprovider"\n', text)
text = re.sub(r'testpaths = \[.*\]\n', 'testpaths = ["tests"]\n', text)
text += f"""
[tool.mutmut]
source_paths = ["pfnav"]
only_mutate = ["{source}"]
also_copy = ["conftest.py", "config", "data", "pfnav"]
pytest_add_cli_args_test_selection = [{tests}]
pytest_add_cli_args = ["-q", "-x"]
"""
open("pyproject.toml", "w").write(text)
EOF
unset PYTHONPATH
export MPLBACKEND=Agg
# pass 1 generates the mutants only (a filter that matches none stops it before any test)
nice -n 10 mutmut run --max-children 1 "generate-only" >/dev/null 2>&1 || true
# the selection: the globs (default: every mutant of the module), every SAMPLE-th of them
python - "$source" "${MUTATION_SAMPLE:-1}" "${globs[@]}" > selected.txt <<'PY'
import fnmatch, json, sys
source, every, globs = sys.argv[1], int(sys.argv[2]), sys.argv[3:] or ["*"]
names = json.load(open(f"mutants/{source}.meta"))["exit_code_by_key"]
chosen = [n for n in names if any(fnmatch.fnmatchcase(n, g) for g in globs)]
print("\n".join(chosen[::every]))
PY
if [ -n "$names_given" ]; then  # rerun exactly these (e.g. an earlier run's survivors)
    echo "$names_given" > selected.txt
fi
echo "mutants selected: $(wc -l < selected.txt) (every ${MUTATION_SAMPLE:-1}-th of the selection)"
start=$(date +%s)
/usr/bin/time -f "mutation run: %U s user + %S s system CPU, %e s wall" \
    nice -n 10 mutmut run --max-children 1 $(cat selected.txt) | tail -2
echo "wall seconds: $(( $(date +%s) - start )); load: $(cut -d' ' -f1-3 /proc/loadavg)"
mutmut results --all true > all_results.txt || true
python - <<'PY'
chosen = set(open("selected.txt").read().split())
with open("all_results.txt") as f, open("results.txt", "w") as out:
    for line in f:
        if line.split(":")[0].strip() in chosen:
            out.write(line)
PY
echo "status counts of the selection:"
awk '{print $NF}' results.txt | sort | uniq -c
grep ': survived' results.txt > survivors.txt || true
echo "survivors ($(wc -l < survivors.txt)):"
cat survivors.txt
