"""hoverfmu verify, regenerate-traces and export-ssp on the command line.

Full-length verification of every stored scenario is ``hoverfmu verify
--all`` (tests/test_native.py runs it with the native FMUs); these tests use a
few stored traces and short traces written into a temporary folder.
"""

import json
import shutil
import zipfile

import numpy as np
import pytest

from hoverfmu.cosim import Scenario
from hoverfmu.cosim.cli import main
from hoverfmu.cosim.hover.results import read_trace, write_trace
from hoverfmu.cosim.verification.traces import DIVERGING_TRACE, TRACES_DIR, StoredTrace, paths, write
from hoverfmu.fmus.kinds import FmuKind

SHORT = "hawkmoth_es_1s"


@pytest.fixture(scope="module")
def short_traces(tmp_path_factory):
    folder = tmp_path_factory.mktemp("traces")
    write(SHORT, Scenario(t_end=1.0), "hawkmoth ES, 1 s", folder)
    # de/dt by differencing z (no rate sensor): this loop diverges at a 2 ms step (t = 0.55 s)
    write("ga_pid_1s", Scenario(controller="pid", pid_gains="ga", t_end=1.0,
                                params={"controller.rate_input": False}), "GA PID, 1 s", folder)
    return folder


def one_line_error(capsys):
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    return error


def test_verify_a_stored_scenario_passes(fmu_dir, capsys):
    assert main(["verify", "--scenario", "hawkmoth_es_z2_w0_0.2", "--fmu-dir", str(fmu_dir)]) == 0
    out = capsys.readouterr().out
    assert "tolerances: z max 0.001" in out and "1 of 1 scenarios pass" in out
    row = next(line for line in out.splitlines() if line.startswith("hawkmoth_es_z2_w0_0.2"))
    assert row.endswith("pass") and "!" not in row


def test_verify_fails_a_trace_that_disagrees(short_traces, fmu_dir, tmp_path, capsys):
    folder = tmp_path / "traces"
    shutil.copytree(short_traces / SHORT, folder / SHORT)
    ref = paths(SHORT, folder)["ref"]
    columns, data = read_trace(ref)
    data[:, 1] *= 1.002  # z off by 0.2 %: beyond the 0.1 % bound
    write_trace(ref, columns, data)
    assert main(["verify", "--scenario", SHORT, "--traces", str(folder), "--fmu-dir", str(fmu_dir)]) == 1
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith(SHORT))
    assert row.endswith("FAIL") and "!" in row and "0 of 1 scenarios pass" in out


def test_verify_with_a_tolerance_passes_on_the_traces_grid_and_bad_ones_are_exit_2(short_traces, native_fmu_dir,
                                                                                     capsys):
    common = ["verify", "--scenario", SHORT, "--traces", str(short_traces), "--fmu-dir", str(native_fmu_dir),
              "--native"]
    assert main(common + ["--tolerance", "1e-4"]) == 0
    out = capsys.readouterr().out
    assert "adaptive step, tolerance 0.0001" in out and "1 of 1 scenarios pass" in out
    assert main(common + ["--tolerance", "1e-4", "--tolerance-derivatives"]) == 0
    with_derivatives = capsys.readouterr().out
    assert "tolerance 0.0001, with the FMUs' derivatives" in with_derivatives
    assert "1 of 1 scenarios pass" in with_derivatives

    def row(text):
        return next(line for line in text.splitlines() if line.startswith(SHORT))
    assert row(with_derivatives) != row(out)  # they reached the run
    for bad in (["--tolerance", "0"], ["--tolerance", "inf"], ["--tolerance", "1e-4", "--convergence"],
                ["--tolerance-derivatives"]):
        assert main(common + bad) == 2
        one_line_error(capsys)


def test_verify_reports_a_diverged_cosimulation_as_a_failure(short_traces, fmu_dir, capsys):
    # the GA-gain PID without its rate input diverges at 2 ms: a failure, not a crash
    assert main(["verify", "--scenario", "ga_pid_1s", "--step", "2e-3", "--traces", str(short_traces),
                 "--fmu-dir", str(fmu_dir)]) == 1
    assert "FAIL (co-simulation diverged" in capsys.readouterr().out


def test_convergence_table_shows_errors_and_orders(short_traces, fmu_dir, capsys):
    assert main(["verify", "--convergence", "--scenario", SHORT, "--traces", str(short_traces),
                 "--fmu-dir", str(fmu_dir)]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in lines[2:6]]
    assert [float(r[0]) for r in rows] == [2e-3, 1e-3, 5e-4, 2.5e-4]
    z_errors = [float(r[1]) for r in rows]
    assert z_errors[1] < z_errors[0] / 3  # second order at the first halving (measured: 2.2)
    assert float(rows[1][2]) > 1.5  # the observed order printed beside it


@pytest.mark.parametrize("arguments", [
    ["--scenario", "no_such_trace"], ["--step", "3e-4", "--scenario", "hawkmoth_es_z2_w0_0.2"],
    ["--step", "-1e-3", "--all"], ["--all", "--scenario", "hawkmoth_es_z2_w0_0.2"], [],
    ["--all", "--traces", "/nonexistent"], ["--scenario", "hawkmoth_es_z2_w0_0.2", "--fmu-dir", "/nonexistent"],
], ids=lambda a: " ".join(a) or "nothing")
def test_verify_bad_input_exits_2_with_one_line(capsys, arguments):
    assert main(["verify", *arguments]) == 2
    one_line_error(capsys)


def test_regenerate_a_trace_reproduces_the_stored_files(tmp_path, capsys):
    name = "hawkmoth_es_z2_w0_0.2"
    assert main(["regenerate-traces", "--trace", name, "--out", str(tmp_path), "--workers", "1"]) == 0
    assert paths(name, tmp_path)["opt"].read_bytes() == paths(name, TRACES_DIR)["opt"].read_bytes()
    # the numbers to the stored traces' cross-machine tolerance (5e-6 of the scale, tests/test_traces.py):
    # byte-identical on the machine that wrote them, not on a CPU whose libm rounds otherwise
    (fresh_columns, fresh_data), (columns, data) = (read_trace(paths(name, f)["ref"]) for f in (tmp_path, TRACES_DIR))
    assert fresh_columns == columns and fresh_data.shape == data.shape
    assert np.all(np.abs(fresh_data - data) <= 5e-6 * np.max(np.abs(data), axis=0))
    fresh, stored = (json.loads(paths(name, f)["meta"].read_text()) for f in (tmp_path, TRACES_DIR))
    assert {k: v for k, v in fresh.items() if k != "versions"} == {k: v for k, v in stored.items() if k != "versions"}


def test_regenerate_unknown_trace_exits_2(tmp_path, capsys):
    assert main(["regenerate-traces", "--trace", "nope", "--out", str(tmp_path / "t")]) == 2
    one_line_error(capsys)
    assert not (tmp_path / "t").exists()


def test_export_ssp_writes_an_archive_with_the_block_fmus(tmp_path, fmu_dir, capsys):
    out = tmp_path / "hawkmoth.ssp"
    assert main(["export-ssp", "--delay", "0.02", "--noise-var", "1e-6", "--t-end", "2", "--fmu-dir", str(fmu_dir),
                 "--out", str(out)]) == 0
    with zipfile.ZipFile(out) as archive:
        assert {"resources/TransportDelay.fmu", "resources/GaussianNoise.fmu"} <= set(archive.namelist())
        ssd = archive.read("SystemStructure.ssd").decode()
    assert 'name="delay"' in ssd and 'name="noise"' in ssd and 'stopTime="2.0"' in ssd
    assert "TransportDelay" in capsys.readouterr().out


@pytest.mark.parametrize("arguments", [
    ["--out", "x.zip"], ["--species", "mosquito", "--out", "x.ssp"], ["--objective", "lift", "--out", "x.ssp"],
    ["--fmu-dir", "/nonexistent", "--out", "x.ssp"],
], ids=lambda a: " ".join(a))
def test_export_ssp_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, arguments, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["export-ssp", *arguments]) == 2
    one_line_error(capsys)
    assert list(tmp_path.iterdir()) == []


def test_verify_table_numbers_are_the_checks(short_traces, fmu_dir):
    """The table prints error/tolerance per metric as computed by hoverfmu.cosim.verification.verify."""
    from hoverfmu.cosim.verification.verify import table, verify

    results = verify([SHORT], 2e-3, short_traces, fmu_dir)
    text = table(results, 2e-3)
    checks = results[0][1]
    assert all(f"{c.error:.2e}/{c.tolerance:.1e}" in text for c in checks)
    assert np.isfinite([c.error for c in checks]).all()


# --- ES filters, and a loop that diverges ------------------------------------------------------------

FILTERED = "hawkmoth_es_z2_w0_0.2_filters"


@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
def test_filtered_es_trace_passes_verify_with_both_kinds(kind, request):
    """Washout, low-pass and demodulation phase on (stored trace): the co-simulation within verify's tolerances."""
    from hoverfmu.cosim.verification.verify import verify

    fmus = request.getfixturevalue("fmu_dir" if kind == "pythonfmu" else "native_fmu_dir")
    [(name, checks, note)] = verify([FILTERED], None, TRACES_DIR, fmus, FmuKind(kind))
    assert note == "" and all(c.passed for c in checks), [(c.name, c.error, c.tolerance) for c in checks]
    # the filters are on: the trace must differ from the plain ES trace by far more than the tolerances
    plain, filtered = (read_trace(paths(n)["ref"])[1] for n in ("hawkmoth_es_z2_w0_0.2", FILTERED))
    assert abs(filtered[-1, 1] - plain[-1, 1]) > 100 * next(c.tolerance for c in checks if c.name == "final z")


@pytest.fixture(scope="module")
def hawkmoth_40s_reference(tmp_path_factory):
    """`hoverfmu reference --species hawkmoth --t-end 40`: (exit code, summary, trace)."""
    out = tmp_path_factory.mktemp("reference_40s")
    code = main(["reference", "--species", "hawkmoth", "--t-end", "40", "--out", str(out)])
    return code, json.loads((out / "summary.json").read_text()), read_trace(out / "trace.csv")


def first_time_beyond(t, z, level):
    """The first sample time with |z| > level (m)."""
    outside = np.nonzero(np.abs(z) > level)[0]
    return float(t[outside[0]]) if outside.size else None


def test_reference_of_the_diverging_hawkmoth_run_stops_at_divergence(hawkmoth_40s_reference):
    code, summary, (columns, trace) = hawkmoth_40s_reference
    assert code == 1 and summary["status"] == "diverged"
    # an independent RK4 (h = 1e-4 and 1e-5 s) diverges at 29.3 s, stated to 0.1 s
    assert summary["failed_at_s"] == pytest.approx(29.3, abs=0.05)
    # the solve stops there (a terminal event) and keeps only the requested samples, one per 2 ms
    # step up to the divergence: without the event it crawls on to 40 s through the blow-up
    time = trace[:, columns.index("time")]
    assert time[-1] <= summary["failed_at_s"] and len(time) == int(summary["failed_at_s"] / 2e-3) + 1
    np.testing.assert_allclose(np.diff(time), 2e-3, rtol=1e-9)


def test_cosimulation_of_hawkmoth_a180_diverges_when_the_reference_does(hawkmoth_40s_reference, native_fmu_dir):
    """Table III's hawkmoth point over 40 s: both solvers diverge, at the same time.

    The growing mode amplifies the step's error, so this runs at 2.5e-4 s (at the default 2 ms the
    co-simulation diverges 0.6 s late: 29.91 s).  Two times are compared: when |z| first exceeds
    1 m (the hover is lost; measured 29.1795 s against the reference's 29.194 s, converging with the
    step: 0.044 s apart at 5e-4 s, 0.002 s at 1e-4 s), within 0.03 s; and the time each run stops
    (29.259 s against 29.3175 s), within 0.1 s: after |z| = 1 m the state blows up in about 0.1 s,
    where the reference stops at its |z| = 1 km event and the co-simulation a little earlier, when
    its fixed-step plant integrator goes non-finite.  Native FMUs: the pythonfmu kind gives the same
    trajectory bit for bit (tests/test_native.py), at 3x the time.
    """
    from hoverfmu.cosim import run

    _, summary, (columns, reference) = hawkmoth_40s_reference
    result, co = run(Scenario(t_end=40.0, step=2.5e-4, record_every=4, native=True), native_fmu_dir)
    assert co["status"] == "diverged"
    assert co["failed_at_s"] == pytest.approx(summary["failed_at_s"], abs=0.1)
    lost_ref = first_time_beyond(reference[:, columns.index("time")], reference[:, columns.index("z")], 1.0)
    lost_co = first_time_beyond(result.column("time"), result.column("z"), 1.0)
    assert lost_co == pytest.approx(lost_ref, abs=0.03)


def test_stored_diverging_trace_ends_where_the_reference_solver_stops(hawkmoth_40s_reference):
    """The trace's recorded failure time is what `hoverfmu reference` gives now (its solve, other sampling)."""
    _, summary, _ = hawkmoth_40s_reference
    trace = StoredTrace(DIVERGING_TRACE)
    # 1e-5 s: the failure time moves by 1.9e-6 s between CPUs (libm's code path; tests/test_traces.py)
    assert trace.failed_at_s == pytest.approx(summary["failed_at_s"], abs=1e-5)
    assert trace.column("time")[-1] == pytest.approx(trace.failed_at_s, abs=1e-3)


def test_verify_the_diverging_trace_at_its_step_and_fail_it_at_2ms(native_fmu_dir, capsys):
    """At the trace's step (2.5e-4 s) the native co-simulation diverges within 0.1 s of the reference
    (measured 0.058 s) and matches it over the first 20 s; at 2 ms it still matches over 20 s but
    diverges 0.59 s late, and verify says so."""
    from hoverfmu.cosim.verification.verify import DIVERGENCE_METRIC, verify

    [(_, checks, note)] = verify([DIVERGING_TRACE], None, TRACES_DIR, native_fmu_dir, FmuKind.NATIVE)
    assert all(c.passed for c in checks), [(c.name, c.error, c.tolerance) for c in checks]
    assert [c.name for c in checks][-1] == DIVERGENCE_METRIC and note.startswith("diverged at 29.")
    [(_, checks, note)] = verify([DIVERGING_TRACE], 2e-3, TRACES_DIR, native_fmu_dir, FmuKind.NATIVE)
    failed = [c.name for c in checks if not c.passed]
    assert failed == [DIVERGENCE_METRIC], [(c.name, c.error, c.tolerance) for c in checks]
    assert 0.4 < checks[-1].error < 0.8


def test_verify_fails_a_run_that_does_not_diverge_where_the_trace_does(short_traces, native_fmu_dir, tmp_path, capsys):
    folder = tmp_path / "traces"
    shutil.copytree(short_traces / SHORT, folder / SHORT)
    meta = paths(SHORT, folder)["meta"]
    record = json.loads(meta.read_text())
    record["divergence"] = {"compared_until_s": 0.5, "failed_at_s": 0.9}  # the loop runs its 1 s
    meta.write_text(json.dumps(record))
    assert main(["verify", "--scenario", SHORT, "--traces", str(folder), "--fmu-dir", str(native_fmu_dir),
                 "--native"]) == 1
    out = capsys.readouterr().out
    assert "FAIL (the co-simulation did not diverge; the reference does at 0.9 s)" in out
