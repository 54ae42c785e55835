"""The façade ``import pad_design as pd``: every name is its module's, loaded lazily."""

import importlib
import subprocess
import sys

import numpy as np
import pytest

import pad_design as pd


@pytest.mark.parametrize("name", sorted(pd.API))
def test_every_facade_name_is_the_modules_own_object(name):
    assert getattr(pd, name) is getattr(importlib.import_module(pd.API[name]), name)
    assert name in dir(pd)


def test_unknown_names_raise_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'tuen'"):
        pd.tuen  # noqa: B018


def test_import_pad_design_loads_no_heavy_package():
    code = (
        "import sys, pad_design as pd; pd.preset; "
        "print(sorted(m for m in ('sympy', 'matplotlib', 'pad_design.simulation.kernel', "
        "'control', 'dask') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_docstring_example_runs_and_tracks(tmp_path):
    """The module docstring's example, end to end: tuned, simulated, header written."""
    p = pd.preset()
    result = pd.tune(p, bandwidth_hz=13.0, speeds_hz=(0.0, 500.0))  # 17 rad/s: 481 Hz
    assert result.passed and "result: PASS" in result.table()
    run = pd.simulate(pd.PadModel(p), pd.VectorDrive(result.controller, 17.0), 0.5)
    speed = np.diff(run["theta"][:, 0]) / np.diff(run.t_s)
    assert np.mean(speed[-400:]) == pytest.approx(17.0, rel=0.01)  # it tracked
    report = pd.pullout_report(run)
    assert not report.pulled_out
    text = pd.write_header(tmp_path / "g.h", pd.HeaderInputs.from_tuning(result, "notebook"))
    assert "PAD_KI_TS" in text and (tmp_path / "g.h").read_text() == text


def test_the_readme_python_example_runs(monkeypatch):
    """The README's 'From Python' block, executed as written (Agg backend)."""
    import pathlib
    import re

    import matplotlib

    matplotlib.use("Agg")
    readme = (pathlib.Path(__file__).resolve().parents[1] / "README.md").read_text("utf-8")
    (block,) = re.findall(r"```python\n(.*?)```", readme, flags=re.S)
    monkeypatch.setattr("builtins.print", lambda *a, **k: None)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["result"].passed
    theta = namespace["run"]["theta"][:, 0]
    assert (theta[-1] - theta[-401]) / (400 * 2.5e-4) == pytest.approx(17.0, rel=0.01)


def test_the_simulation_package_exposes_simulate_as_the_readme_says():
    import pad_design.simulation as sim
    from pad_design.simulation import integrate, sweep

    assert sim.simulate is integrate.simulate and sim.pullout_map is sweep.pullout_map
    with pytest.raises(AttributeError):
        sim.simulat  # noqa: B018


def test_no_facade_name_is_shadowed_by_a_submodule():
    """`import pad_design.x` binds pad_design.x to the module: a façade name must not be one."""
    import pkgutil

    submodules = {m.name for m in pkgutil.iter_modules(pd.__path__)}
    assert not submodules & set(pd.API)


@pytest.mark.parametrize(
    "qualname",
    [
        "pad_design.tuning.tune",
        "pad_design.simulation.integrate.simulate",
        "pad_design.simulation.sweep.pullout_map",
    ],
)
def test_the_examples_in_the_docstrings_run(qualname):
    """The numpydoc Examples of the main entry points, run as doctests."""
    import doctest

    module_name, _, name = qualname.rpartition(".")
    fn = getattr(importlib.import_module(module_name), name)
    finder = doctest.DocTestFinder(recurse=False)
    (test,) = finder.find(fn, name, globs={})
    assert test.examples  # there are examples
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    result = runner.run(test, out=lambda s: None)
    assert result.failed == 0, f"{result.failed} example(s) of {qualname} failed"
