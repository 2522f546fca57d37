"""The workflow's entry point (pfnav.workflow.cli): the literals a rule passes read back as
the same objects, the arguments take the kinds the stages declare, and importing it loads
no solver, plotting or workflow stack."""

import subprocess
import sys

import numpy as np
import pytest

from pfnav.workflow import cli


@pytest.mark.parametrize(
    "obj",
    [
        {"a": [1, 2.5, None, True], "b": {"c": "x'y", 3: (1, 2)}},
        {("dubins", "bit_star", 1.0): "results/dubins_planners/dubins/bit_star_1.0s.csv"},
        [("single_integrator", "upwind", "results/backends/single_integrator/upwind")],
        {"pi": 3.141592653589793, "tiny": 1e-300, "neg": -0.0, "one": (1,), "u": "∫ b ds\n"},
    ],
)
def test_a_literal_reads_back_as_the_same_objects(obj):
    text = cli.literal(obj)
    args = cli.parser().parse_args(["table_backends", "--runs", text, "--out", "t.csv"])
    assert cli._same(args.runs, obj)


@pytest.mark.parametrize(
    "obj", [{"x": np.float64(1.0)}, [float("nan")], {"p": object()}, {"s": {1, 2}}]
)
def test_a_value_without_a_literal_form_is_refused(obj):
    with pytest.raises(TypeError, match="literal form|read back"):
        cli.literal(obj)


def test_arguments_take_the_kinds_the_stage_declares():
    args = cli.parser().parse_args(
        ["scale_case", "--scale", "{}", "--experiments", "{'a': 1}", "--map", "astar"]
        + ["--backend", "upwind", "--side", "50", "--out", "o.json"]
    )
    assert args.side == 50 and args.experiments == {"a": 1} and args.map == "astar"
    args = cli.parser().parse_args(["table_scale", "--cases", "a.json", "b.json", "--out", "t"])
    assert args.cases == ["a.json", "b.json"]
    with pytest.raises(SystemExit):
        cli.parser().parse_args(["table_scale", "--out", "t"])  # --cases is required


def test_main_runs_the_stage_with_the_parsed_arguments(monkeypatch, capsys):
    """Positional arguments in the signature's order, those after ``*`` by keyword."""
    monkeypatch.setitem(cli.STAGES, "echo", cli.Stage("builtins:print", "b a:int * sep"))
    assert cli.main(["echo", "--a", "7", "--sep", "+", "--b", "x"]) == 0
    assert capsys.readouterr().out == "x+7\n"


def test_every_stage_calls_a_function_that_exists_with_its_arguments():
    """Each stage's function exists and takes the stage's arguments (positional ones by
    position, keyword ones by name), without importing more than the stage's module."""
    import importlib
    import inspect

    for name, st in cli.STAGES.items():
        module, _, fn_name = st.function.partition(":")
        fn = getattr(importlib.import_module(module), fn_name)
        args = st.arguments()
        sig = inspect.signature(fn)
        sig.bind(*(n for n, _, kw in args if not kw), **{n: n for n, _, kw in args if kw})
        assert all(kind in cli.KINDS for _, kind, _ in args), name


def test_importing_the_entry_point_loads_no_heavy_stack():
    code = (
        "import sys, pfnav.workflow.cli as c; c.parser(); "
        "print(sorted({m.split('.')[0] for m in sys.modules} & "
        "{'matplotlib', 'cvxpy', 'clarabel', 'scipy', 'snakemake', 'skimage', 'yaml'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    listed = subprocess.run(
        [sys.executable, "-m", "pfnav.workflow.cli", "--list"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert listed.stdout.split() == list(cli.STAGES)
