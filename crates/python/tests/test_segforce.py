"""The Python package's tests: run after `pip install` of the wheel into a fresh virtual
environment (scripts/test-python), never against the source tree."""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import segforce


def test_the_package_under_test_is_the_installed_one():
    assert "site-packages" in segforce.__file__, segforce.__file__

# The scenario of the runs below: the built-in default's flow, at the size of `--quick`.
SCENARIO = {
    "version": 1,
    "seed": 3,
    "domain": {"length": 15.0, "width": 10.0, "depth": 30.0},
    "flow": {
        "type": "controlled-velocity",
        "overburden_pressure": 1000.0,
        "shear_rate": 30.0,
        "normalized_curvature": 2.0,
        "gravity": 9.81,
    },
    "intruder": {"size_ratio": 2.0},
}


def paper_f_g(r):
    """Eq. (3.4) with the paper's printed coefficients, written out here."""
    return (1 - 1.43 * np.exp(-r / 0.92)) * (1 + 3.55 * np.exp(-r / 2.94))


def paper_f_k(r):
    """Eq. (3.5) with the paper's printed coefficients."""
    return 0.19 * np.tanh((r - 1) / 0.59) * (1 + 3.63 * np.exp(-r / 5.48))


def test_factors_are_the_papers_forms_on_arrays_and_scalars():
    r = np.linspace(0.3, 8.0, 40).reshape(8, 5)
    assert segforce.f_g(r).shape == (8, 5)
    np.testing.assert_allclose(segforce.f_g(r), paper_f_g(r), rtol=1e-12)
    np.testing.assert_allclose(segforce.f_k(r), paper_f_k(r), rtol=1e-12)
    assert isinstance(segforce.f_g(2.0), float)
    assert segforce.f_k(1.0) == 0.0


def test_a_coefficient_file_of_ones_own_is_used(tmp_path):
    own = tmp_path / "own.toml"
    own.write_text("[f_g]\nc1 = 0.0\nR1 = 1.0\nc2 = 0.0\nR2 = 1.0\n"
                   "[f_k]\nf_inf = 1.0\nR1 = 1.0\nc2 = 0.0\nR2 = 1.0\n")
    assert segforce.f_g([1.0, 3.0], coefficients=own).tolist() == [1.0, 1.0]
    np.testing.assert_allclose(segforce.f_k(3.0, coefficients=str(own)), math.tanh(2.0))
    own.write_text("[f_g]\nc1 = 0.0\n")
    with pytest.raises(ValueError, match="R1"):
        segforce.f_g(2.0, coefficients=own)


def test_friction_is_the_reference_curve():
    i = np.array([1e-3, 0.1, 0.8, 10.0])
    np.testing.assert_allclose(segforce.friction(i), 0.36 + 0.58 / (0.8 / i + 1), rtol=1e-14)
    assert segforce.friction(0.8) == pytest.approx(0.36 + 0.29)
    with pytest.raises(ValueError, match="mu_2 - mu_s"):
        segforce.friction(0.1, mu_s=0.5, mu_2=0.4)


def test_predict_is_the_scaling_law_written_out_and_broadcasts():
    d, rho, g = 0.005, 2500.0, 9.81
    r = np.array([1.5, 2.0, 3.0])
    p, dp, rate, drate = 1300.0, -14000.0, 25.0, np.array([[0.0], [-2000.0]])
    out = segforce.predict(r, p, dp, rate, drate, gravity_z=g)
    assert out["segregation_force"].shape == (2, 3)
    volume = math.pi * (r * d) ** 3 / 6
    expected = -paper_f_g(r) * dp * volume + paper_f_k(r) * p / rate * drate * volume
    np.testing.assert_allclose(out["segregation_force"], expected, rtol=1e-10)
    np.testing.assert_allclose(out["weight"], rho * volume * g * np.ones((2, 1)), rtol=1e-12)
    np.testing.assert_allclose(out["ratio"], expected / (rho * volume * g), rtol=1e-10)
    assert np.all(out["segregation_force_stderr"] == 0.0)
    silo = segforce.predict(2.0, p, 0.0, rate, -2000.0, gravity_z=0.0)
    assert math.isnan(silo["ratio"]) and silo["weight"] == 0.0


def test_predict_propagates_the_errors_given():
    out = segforce.predict(2.0, 1300.0, -14000.0, 25.0, -2000.0, pressure_gradient_stderr=100.0)
    volume = math.pi * 0.01 ** 3 / 6
    assert out["segregation_force_stderr"] == pytest.approx(paper_f_g(2.0) * volume * 100.0)


def test_predict_names_the_bad_quantity_and_its_element():
    with pytest.raises(ValueError, match="element 1.*pressure"):
        segforce.predict(2.0, [1300.0, -5.0], -14000.0, 25.0, 0.0)
    with pytest.raises(ValueError, match="shear_rate_stderr"):
        segforce.predict(2.0, 1300.0, -14000.0, 25.0, 0.0, shear_rate_stderr=-1.0)


def test_a_bad_scenario_is_refused_naming_the_key(tmp_path):
    bad = json.loads(json.dumps(SCENARIO))
    bad["flow"]["overburden_presure"] = 1000.0
    with pytest.raises(ValueError, match="overburden_presure") as refused:
        segforce.run(bad, tmp_path / "bad", quick=True)
    # A dict has no lines: the message names the key, not a line of a TOML text.
    assert "line" not in str(refused.value) and "TOML" not in str(refused.value), refused.value
    assert not (tmp_path / "bad").exists()
    with pytest.raises(ValueError, match="output"):
        segforce.run(SCENARIO)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """One quick run from a dict, with a progress callback."""
    calls = []
    directory = tmp_path_factory.mktemp("runs") / "dict"
    run = segforce.run(SCENARIO, directory, quick=True,
                       progress=lambda *a: calls.append(a))
    return run, calls


def test_a_run_from_a_dict_finishes_reports_progress_and_reads_back(finished):
    run, calls = finished
    assert len(calls) >= 2
    steps = [c[0] for c in calls]
    assert steps == sorted(steps) and all(c[0] <= c[1] for c in calls)
    assert run.scenario["seed"] == 3
    assert run.summary["schema"] == "segforce-summary"
    profiles = run.profiles
    for column in ("z", "shear_rate", "pressure", "packing_fraction"):
        assert column in profiles.columns, column
    assert run.units["profiles"]["z"] == "m"
    force = run.intruder["segregation_force"]
    # NaN before the intruder is tethered, a number at every sample after.
    assert np.isfinite(force).sum() > 10 and np.isfinite(force.iloc[-1])


def test_a_summary_that_does_not_match_is_refused_naming_its_field(finished, tmp_path):
    run, _ = finished
    broken = tmp_path / "broken"
    shutil.copytree(run.path, broken)
    summary = json.loads((broken / "summary.json").read_text())
    del summary["flow_depth"]
    (broken / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ValueError, match="summary.json.*`flow_depth`"):
        segforce.read_run(broken)


def test_pandas_and_polars_read_a_run_alike(finished):
    run, _ = finished
    polars_run = segforce.read_run(run.path, backend="polars")
    for name in ("profiles", "intruder", "global"):
        assert list(run.table(name).columns) == list(polars_run.table(name).columns)
        np.testing.assert_array_equal(run.table(name)["time" if name != "profiles" else "z"],
                                      polars_run.table(name)["time" if name != "profiles" else "z"])
        assert run.table(name).attrs["units"] == polars_run.table(name).attrs["units"]
        assert run.table(name).attrs["units"] == run.units[name] != {}
    with pytest.raises(ValueError, match="backend"):
        segforce.read_run(run.path, backend="excel")


def test_the_same_run_from_its_file_and_from_the_cli_is_the_same(finished, tmp_path):
    """A scenario from a dict and from a TOML file give one summary; with SEGFORCE_BIN (the
    CLI that scripts/test-python sets), `segforce run` gives it too."""
    run, _ = finished
    summary = json.loads((run.path / "summary.json").read_text())
    scenario_file = tmp_path / "scenario.toml"
    scenario_file.write_text((run.path / "scenario.resolved.toml").read_text())
    again = segforce.run(scenario_file, tmp_path / "file", progress=False)
    np.testing.assert_array_equal(again.intruder["segregation_force"],
                                  run.intruder["segregation_force"])
    binary = os.environ.get("SEGFORCE_BIN")
    if binary is None:
        pytest.skip("SEGFORCE_BIN not set: no CLI to compare with")
    subprocess.run([binary, "run", str(scenario_file), "-o", str(tmp_path / "cli")],
                   check=True, capture_output=True)
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert cli["intruders"] == summary["intruders"]


def test_a_run_stopped_by_its_callback_resumes_to_the_same_result(finished, tmp_path):
    run, _ = finished

    def stop_midway(step, end_step, time, phase):
        if step > end_step // 2:
            raise InterruptedError("enough")

    scenario_file = tmp_path / "scenario.toml"
    scenario_file.write_text((run.path / "scenario.resolved.toml").read_text())
    with pytest.raises(InterruptedError, match="enough"):
        segforce.run(scenario_file, tmp_path / "stopped", progress=stop_midway)
    assert (tmp_path / "stopped" / "checkpoint.bin").exists()
    assert not (tmp_path / "stopped" / "summary.json").exists()
    with pytest.raises(FileNotFoundError, match="not a finished segforce run"):
        segforce.read_run(tmp_path / "stopped")
    resumed = segforce.run(resume=tmp_path / "stopped")  # the default progress line
    np.testing.assert_array_equal(resumed.intruder["segregation_force"],
                                  run.intruder["segregation_force"])
    assert (json.loads((resumed.path / "summary.json").read_text())["intruders"]
            == json.loads((run.path / "summary.json").read_text())["intruders"])


CTRL_C_CHILD = """
import json, sys, segforce
def first_call(step, end_step, time, phase):
    print("running", flush=True)
try:
    segforce.run(json.loads(sys.argv[1]), sys.argv[2], quick=True, progress=first_call)
except KeyboardInterrupt as e:
    print("KeyboardInterrupt:", e, flush=True)
"""


def test_ctrl_c_stops_a_run_within_seconds_and_the_resume_finishes_it(finished, tmp_path):
    """SIGINT to a Python process inside segforce.run, as Ctrl-C at a prompt sends it."""
    import signal
    import time

    run, _ = finished
    child = subprocess.Popen(
        [sys.executable, "-c", CTRL_C_CHILD, json.dumps(SCENARIO), str(tmp_path / "stopped")],
        stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "running"
    child.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out, _ = child.communicate(timeout=60)
    took = time.monotonic() - sent
    assert took < 3.0, f"{took:.1f} s from SIGINT to the end of the process"
    assert "KeyboardInterrupt: stopped with a checkpoint in" in out, out
    assert (tmp_path / "stopped" / "checkpoint.bin").exists()
    assert not (tmp_path / "stopped" / "summary.json").exists()
    resumed = segforce.run(resume=tmp_path / "stopped", progress=False)
    np.testing.assert_array_equal(resumed.intruder["segregation_force"],
                                  run.intruder["segregation_force"])


def test_every_docstring_example_runs(finished, tmp_path, monkeypatch):
    """The examples in the package's docstrings, as doctests, in a scratch directory."""
    import doctest
    import importlib

    run, _ = finished
    monkeypatch.chdir(tmp_path)
    attempted = 0
    for name in ("segforce", "segforce._law", "segforce._tables", "segforce._run"):
        result = doctest.testmod(
            importlib.import_module(name),
            extraglobs={"segforce": segforce, "finished_run": str(run.path)},
            optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        assert result.failed == 0, f"{name}: {result.failed} examples failed (above)"
        attempted += result.attempted
    assert attempted >= 12


def test_every_public_name_has_a_docstring():
    for name in segforce.__all__:
        assert getattr(segforce, name).__doc__, name
    for name in ("table", "units", "profiles", "intruder", "global_", "profiles_raw",
                 "scenario"):
        assert getattr(segforce.Run, name).__doc__, f"Run.{name}"


def test_a_size_ratio_beyond_the_fitted_ones_warns():
    with pytest.warns(UserWarning, match=r"R = 9 outside .* fitted over \(0.2 to 7\)"):
        segforce.f_k([2.0, 9.0])
    with pytest.warns(UserWarning, match="extrapolated"):
        segforce.predict(size_ratio=0.1, pressure=1000.0, pressure_gradient=-13000.0,
                         shear_rate=20.0, shear_rate_gradient=-4000.0)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        segforce.f_g([0.5, 2.0, 6.0])


def test_built_in_coefficient_sets_go_by_name(tmp_path):
    text = segforce.coefficient_sets()["jing2021"]
    (tmp_path / "copy.toml").write_text(text)
    r = np.array([0.5, 2.0, 5.0])
    np.testing.assert_array_equal(segforce.f_k(r, "jing2021"), segforce.f_k(r))
    np.testing.assert_array_equal(segforce.f_g(r, tmp_path / "copy.toml"), segforce.f_g(r))


def test_a_campaign_table_reads_with_its_units(tmp_path):
    (tmp_path / "results.csv").write_text("case,size_ratio,segregation_force\n0,2.0,0.013\n")
    (tmp_path / "results.units.csv").write_text(
        "column,unit\ncase,\nsize_ratio,\nsegregation_force,N\n")
    table = segforce.read_table(tmp_path)
    assert table["segregation_force"].tolist() == [0.013]
    assert table.attrs["units"]["segregation_force"] == "N"
    table = segforce.read_table(tmp_path / "results.csv", backend="polars")
    assert table.shape == (1, 3)
    assert table.attrs["units"]["segregation_force"] == "N"
    with pytest.raises(FileNotFoundError, match="campaign collect"):
        segforce.read_table(tmp_path / "missing")


# The repository this test file sits in: its committed validation campaigns are real tables.
REPOSITORY = Path(__file__).resolve().parents[3]


def test_fit_gives_what_the_cli_fit_writes(tmp_path):
    """segforce.fit reaches the campaign crate's fits: on the committed force-scales table
    f_k(2) is a slope with an error, and with SEGFORCE_BIN it is the CLI's fits.json."""
    table = REPOSITORY / "validation" / "force-scales"
    fits = segforce.fit(table)
    two = next(s for s in fits["size_ratios"] if s["size_ratio"] == 2.0)
    assert 0.3 < two["kinematic"]["slope"] < 1.0
    assert 0.0 < two["kinematic"]["stderr"] < 0.2
    with pytest.raises(FileNotFoundError, match="campaign collect"):
        segforce.fit(tmp_path)
    binary = os.environ.get("SEGFORCE_BIN")
    if binary is None:
        pytest.skip("SEGFORCE_BIN not set: no CLI to compare with")
    subprocess.run([binary, "fit", str(table), "-o", str(tmp_path / "fits.json")],
                   check=True, capture_output=True)
    assert json.loads((tmp_path / "fits.json").read_text()) == fits


def test_plot_draws_a_campaigns_figures_as_the_cli_does(tmp_path):
    """segforce.plot reaches the study's figures: the committed flows table gives fig. 6a
    and fig. 7's breakdown, each file written, the same files `segforce plot` lists."""
    table = REPOSITORY / "validation" / "flows"
    paths = segforce.plot(table, tmp_path / "py", formats=["svg"])
    names = sorted(Path(p).name for p in paths)
    assert "fig6a-predicted.svg" in names and "fig7-breakdown.svg" in names, names
    assert all(Path(p).stat().st_size > 0 for p in paths)
    with pytest.raises(FileNotFoundError, match="campaign collect"):
        segforce.plot(tmp_path / "nothing")
    binary = os.environ.get("SEGFORCE_BIN")
    if binary is None:
        pytest.skip("SEGFORCE_BIN not set: no CLI to compare with")
    out = subprocess.run([binary, "plot", str(table), "-o", str(tmp_path / "cli"),
                          "--format", "svg"], check=True, capture_output=True, text=True)
    assert sorted(Path(p).name for p in out.stdout.split()) == names


def test_validate_reports_as_the_cli_did(tmp_path):
    """segforce.validate reaches the study's validation: over a copy of the repository's
    force-scales campaign it gives f_k(2) and f_g(2) as the committed results.json (which
    `segforce validate` wrote) has them, and writes the report."""
    for part in ["campaigns", "scenarios", "validation/force-scales"]:
        shutil.copytree(REPOSITORY / part, tmp_path / part)
    results = segforce.validate(tmp_path)
    committed = json.loads((REPOSITORY / "validation" / "results.json").read_text())
    for name in ["f_k_R2", "f_g_R2"]:
        assert results["entries"][name] == committed["entries"][name], name
    assert (tmp_path / "VALIDATION.md").stat().st_size > 0
    with pytest.raises(ValueError, match="no validation campaigns"):
        segforce.validate(tmp_path / "validation")
