#!/usr/bin/env bash
# Mutation run (mutmut 3) over one core module, restricted to the fast unit tests that
# exercise it. Reproduces the record in docs/mutation.md; never part of the default tests.
#
#   tools/run_mutation.sh MODULE [MUTANT_GLOB ...]
#
# MODULE is one of: simulate feedback program markov soundness path_metrics.
# MUTANT_GLOB restricts the run to some mutants (mutmut names them
# pfnav.<module>.x_<function>__mutmut_<n>, methods pfnav.<module>.xǁ<Class>ǁ<method>__mutmut_<n>);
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

# tests per module: fast unit tests that call the module (and the mutation-kill tests)
case "$module" in
simulate)
    tests='"tests/test_closed_loop.py", "tests/test_mutation_kills.py", "-m", "not slow"'
    default_glob=() ;;
feedback)
    tests='"tests/test_closed_loop.py", "tests/test_program.py", "tests/test_mutation_kills.py", "-m", "not slow"'
    default_glob=() ;;
program)
    tests='"tests/test_program.py", "tests/test_mutation_kills.py", "-m", "not slow"'
    default_glob=("pfnav.program.x_constraints__mutmut_*" "pfnav.program.x_enforce_pointwise__mutmut_*"
        "pfnav.program.x_read_solution__mutmut_*") ;;
markov)
    tests='"tests/test_markov_chain.py", "tests/test_mutation_kills.py", "-m", "not slow"'
    default_glob=("pfnav.markov.x_upwind_generator__mutmut_*" "pfnav.markov.x_face_outflow__mutmut_*") ;;
soundness)
    tests='"tests/test_soundness.py", "tests/test_mutation_kills.py", "-m", "not slow"'
    default_glob=() ;;
path_metrics)
    tests='"tests/test_path_metrics.py", "tests/test_mutation_kills.py", "-m", "not slow"'
    default_glob=() ;;
*)
    echo "unknown module '$module'; expected one of: simulate feedback program markov soundness path_metrics" >&2
    exit 2 ;;
esac
globs=("$@")
if [ ${#globs[@]} -eq 0 ] && [ ${#default_glob[@]} -gt 0 ]; then
    globs=("${default_glob[@]}")
fi

rm -rf "$work"
mkdir -p "$work"
(cd "$root" && git ls-files -z | xargs -0 tar cf - 2>/dev/null) | tar xf - -C "$work"
# the tests of the worktree (possibly uncommitted) are the ones to measure
cp "$root"/tests/*.py "$work/tests/"
cd "$work"
# replace the project's pytest options (nbval, notebooks) by a plain unit-test run
python - "$module" "$tests" <<'EOF'
import re, sys
import os
module, tests = sys.argv[1], sys.argv[2]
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
only_mutate = ["pfnav/{module}.py"]
also_copy = ["conftest.py", "config", "data", "pfnav"]
pytest_add_cli_args_test_selection = [{tests}]
pytest_add_cli_args = ["-q", "-x"]
"""
open("pyproject.toml", "w").write(text)
EOF
unset PYTHONPATH
export MPLBACKEND=Agg
start=$(date +%s)
nice -n 10 mutmut run --max-children 1 "${globs[@]}" | tail -5
echo "wall seconds: $(( $(date +%s) - start ))"
mutmut results > survivors.txt || true
echo "survivors ($(grep -c ': survived' survivors.txt || true)):"
grep ': survived' survivors.txt || true
