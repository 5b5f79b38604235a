"""hoverfmu sweep: grid expansion and validation, the store, resume, failures, and SIGKILL mid-sweep."""

import csv
import json
import logging
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import cloudpickle
import psutil
import pytest

from hoverfmu.cosim import Scenario, run
from hoverfmu.cosim.cli import main
from hoverfmu.cosim.hover.results import read_trace
from hoverfmu.cosim.studies.dask_runner import content_hash, read_fmus, worker_fmu_dir
from hoverfmu.cosim.studies.store import finished, read_records
from hoverfmu.cosim.studies.sweep import (
    ResultStore,
    SweepError,
    batch_group,
    execute_sweep,
    load_sweep,
    run_id,
    run_task,
)

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the instrumented tasks below run on workers

SWEEP = """
[base]
t_end = 0.2
[grid]
species = ["hawkmoth", "hoverfly"]
w0 = [0.2, -0.2]
"""
DIVERGING = {"plant.kd1": 0, "plant.kd2": 0, "K": 1e9}  # tests/test_cli.py: non-finite before 1 s




def write(path, text):
    path.write_text(text)
    return path


def rows(out):
    with open(out / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


# --- instrumented tasks (pickled by value onto the workers) -------------------------------

def counting_task(count_dir, fail_ids=()):
    """run_task that leaves one file per execution in ``count_dir``; it raises for ``fail_ids``."""

    def task(options, fmu_hash, keep_trace):
        identity = run_id(Scenario(**options))
        (Path(count_dir) / f"{identity}-{uuid.uuid4().hex}").touch()
        if identity in fail_ids:
            raise RuntimeError("injected failure")
        return run_task(options, fmu_hash, keep_trace)
    return task


def executions(count_dir):
    counts = {}
    for path in Path(count_dir).iterdir():
        identity = path.name.split("-")[0]
        counts[identity] = counts.get(identity, 0) + 1
    return counts


# --- the sweep file ----------------------------------------------------------------------------

def test_grid_is_the_cartesian_product_over_the_base(tmp_path):
    sweep = load_sweep(write(tmp_path / "s.toml", SWEEP + '[grid.params]\n"controller.K" = [5000, 10000]\n'))
    assert sweep.grid_points == 8 and len(sweep.runs) == 8
    scenarios = [s for _, s in sweep.runs]
    assert [(s.species, s.w0, s.params["controller.K"]) for s in scenarios[:3]] == [
        ("hawkmoth", 0.2, 5000), ("hawkmoth", 0.2, 10000), ("hawkmoth", -0.2, 5000)]  # last key fastest
    assert all(s.t_end == 0.2 for s in scenarios)
    assert sweep.axes() == ["species", "w0", "params.controller.K"]


def test_duplicate_grid_points_collapse_and_ids_are_stable(tmp_path):
    sweep = load_sweep(write(tmp_path / "s.toml", "[base]\nt_end = 1\n[grid]\nw0 = [0, 0.0, 0.3]\nseed = [1, 1]\n"))
    assert sweep.grid_points == 6 and len(sweep.runs) == 2
    assert run_id(Scenario(w0=0, t_end=1)) == run_id(Scenario(w0=0.0, t_end=1.0))
    assert run_id(Scenario(params={"K": 5000})) == run_id(Scenario(params={"K": 5000.0}))
    assert run_id(Scenario(seed=1)) != run_id(Scenario(seed=2))
    # pinned: a change of the identity (also a new Scenario field) makes every existing store rerun from
    # scratch; update the value when that is intended
    assert run_id(Scenario()) == "88a8d5c11b848b59"


BAD_SWEEPS = {
    "malformed TOML": "[grid\nw0 = [1]",
    "no grid": "[base]\nw0 = 0.3\n",
    "empty grid": "[grid]\n",
    "grid value not a list": "[grid]\nw0 = 0.3\n",
    "empty list": "[grid]\nw0 = []\n",
    "unknown option in base": "[base]\ncolour = 1\n[grid]\nw0 = [0.2]\n",
    "unknown option in grid": "[grid]\nspeed = [1]\n",
    "unknown table": "[grid]\nw0 = [0.2]\n[extra]\nx = 1\n",
    "base not a table": "base = 3\n[grid]\nw0 = [0.2]\n",
    "invalid value in one point": "[grid]\nspecies = ['hawkmoth', 'mosquito']\n",
    "invalid number in one point": "[grid]\nt_end = [1.0, -1.0]\n",
    "unknown parameter": "[grid.params]\nnonsense = [1, 2]\n",
    "invalid parameter value": "[base]\ncontroller = 'pid'\n[grid.params]\n'controller.I_F' = [1e-7, 0]\n",
    "params not lists": "[grid.params]\nK = 5000\n",
}


@pytest.mark.parametrize("content", BAD_SWEEPS.values(), ids=BAD_SWEEPS.keys())
def test_bad_sweep_file_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, content):
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path / "s.toml", content)), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    assert not out.exists()


@pytest.mark.parametrize("arguments", [["missing.toml"], ["{sweep}", "--workers", "0"],
                                       ["{sweep}", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
                                       ["{sweep}", "--tolerance-derivatives"]])
def test_bad_sweep_arguments(tmp_path, capsys, arguments):
    sweep = write(tmp_path / "s.toml", SWEEP)
    out = tmp_path / "out"
    assert main(["sweep", *(a.format(sweep=sweep) for a in arguments), "--out", str(out)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not out.exists()


def test_unreachable_scheduler_is_bad_input(tmp_path, capsys, monkeypatch, fmu_dir):
    monkeypatch.setattr("hoverfmu.cosim.studies.dask_runner.CONNECT_TIMEOUT_S", 1)
    out = tmp_path / "out"
    code = main(["sweep", str(write(tmp_path / "s.toml", SWEEP)), "--scheduler", "tcp://127.0.0.1:9",
                 "--fmu-dir", str(fmu_dir), "--out", str(out)])
    assert code == 2 and "cannot connect to the Dask scheduler" in capsys.readouterr().err
    assert not out.exists()


def test_out_folder_that_is_not_a_sweep_is_refused(tmp_path, capsys, fmu_dir):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["sweep", str(write(tmp_path / "s.toml", SWEEP)), "--fmu-dir", str(fmu_dir),
                 "--out", str(out)]) == 2
    assert "holds no sweep" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


# --- the store -----------------------------------------------------------------------------------

def test_store_refuses_other_fmus_and_a_second_writer(tmp_path):
    store = ResultStore(tmp_path / "out")
    store.open("a" * 16, {})
    with pytest.raises(SweepError, match="another sweep"):
        ResultStore(tmp_path / "out").open("a" * 16, {})
    store.close()
    with pytest.raises(SweepError, match="other FMUs"):
        ResultStore(tmp_path / "out").check("b" * 16)
    ResultStore(tmp_path / "out").open("a" * 16, {})  # the lock was released


def test_an_interrupt_inside_add_loses_no_run_the_journal_holds(tmp_path, monkeypatch):
    """SIGINT raises KeyboardInterrupt at any bytecode of add(); whatever the journal holds then must reach a
    part when the sweep closes the store, which deletes the journal."""
    from hoverfmu.cosim.studies import store as store_module

    def record(i):
        return store_module.make_record(f"{i:016x}", {"species": "hawkmoth", "w0": 0.1 * i},
                                        {"summary": {"status": "ok", "final_z": float(i)}}, "a" * 16)

    real_row, calls = store_module.table_row, []

    def interrupted_row(rec):
        calls.append(rec["id"])
        if len(calls) == 4:  # the second record of the second batch
            raise KeyboardInterrupt
        return real_row(rec)

    out = tmp_path / "out"
    store = ResultStore(out)
    store.open("a" * 16, {})
    monkeypatch.setattr(store_module, "table_row", interrupted_row)
    store.add([record(1), record(2)])
    with pytest.raises(KeyboardInterrupt):
        store.add([record(3), record(4)])
    lines = [line for path in (out / "journal").glob("*.jsonl") for line in path.read_text().split()]
    in_journal = {json.loads(line)["id"] for line in lines}
    store.close()
    assert {f"{i:016x}" for i in (1, 2)} <= in_journal
    assert not list((out / "journal").glob("*.jsonl"))
    assert in_journal <= set(finished(out)) == set(store.statuses)


def _stream_handler_levels():
    """The levels of the stream handlers a distributed.worker record passes through in this process."""
    logger, levels = logging.getLogger("distributed.worker"), []
    while logger:
        levels += [h.level for h in logger.handlers if isinstance(h, logging.StreamHandler)]
        logger = logger.parent if logger.propagate else None
    return levels


def test_the_local_cluster_s_workers_print_only_critical_records(client):
    """As a LocalCluster closes, a worker's heartbeat can meet the scheduler's closed stream and print an ERROR
    with a traceback after a sweep that went well: open_client's workers print nothing below CRITICAL."""
    for levels in client.run(_stream_handler_levels).values():
        assert levels and min(levels) == logging.CRITICAL


def test_small_sweep_on_two_workers(tmp_path, client, fmu_hash, fmu_dir):
    sweep = load_sweep(write(tmp_path / "s.toml", SWEEP))
    out = tmp_path / "out"
    report = execute_sweep(sweep, out, client, fmu_hash, keep_traces=True)
    assert (report.total, report.skipped, report.ran, report.counts) == (4, 0, 4, {"ok": 4})
    table = rows(out)
    assert [r["id"] for r in table] == [i for i, _ in sweep.runs]
    assert [(r["species"], float(r["w0"])) for r in table] == [
        ("hawkmoth", 0.2), ("hawkmoth", -0.2), ("hoverfly", 0.2), ("hoverfly", -0.2)]
    # same code, inputs and FMUs in another process: the numbers must be the same to round-off
    _, direct = run(sweep.runs[3][1], fmu_dir)
    assert float(table[3]["final_z"]) == pytest.approx(direct["final_z"], rel=1e-12)
    assert int(table[3]["steps"]) == 100 and float(table[3]["task_time_s"]) > 0
    columns, data = read_trace(out / table[3]["trace"])
    assert columns[:2] == ["time", "z"] and data.shape[0] == 101
    (record,) = read_records(out, {table[3]["id"]})
    assert record["scenario"]["species"] == "hoverfly" and record["fmu_hash"] == fmu_hash
    assert record["summary"]["final_z"] == direct["final_z"]  # the Parquet table keeps every bit
    assert not list(out.rglob("*.part")) and not list((out / "journal").iterdir())


def test_fmus_reach_the_workers_byte_for_byte(client, fmu_hash, fmu_dir):
    def worker_hash(h):
        return content_hash({f"pythonfmu/{p.name}": p.read_bytes() for p in worker_fmu_dir(h).iterdir()})
    hashes = {client.submit(worker_hash, fmu_hash, pure=False, workers=[w]).result()
              for w in client.scheduler_info()["workers"]}
    assert hashes == {content_hash(read_fmus(fmu_dir))} == {fmu_hash}


def test_resume_runs_only_what_is_missing(tmp_path, client, fmu_hash):
    out, count_dir = tmp_path / "out", tmp_path / "count"
    count_dir.mkdir()
    first = load_sweep(write(tmp_path / "a.toml", "[base]\nt_end = 0.2\n[grid]\nw0 = [0.1, 0.2, 0.3]\n"))
    execute_sweep(first, out, client, fmu_hash, task=counting_task(count_dir))
    before = list(read_records(out))
    assert sum(executions(count_dir).values()) == 3

    bigger = load_sweep(write(tmp_path / "b.toml", "[base]\nt_end = 0.2\n[grid]\nw0 = [0.1, 0.2, 0.3, 0.4, 0.5]\n"))
    report = execute_sweep(bigger, out, client, fmu_hash, task=counting_task(count_dir))
    assert (report.skipped, report.ran) == (3, 2)
    assert sorted(executions(count_dir).values()) == [1] * 5  # each run executed exactly once
    after = {r["id"]: r for r in read_records(out)}
    assert all(after[r["id"]] == r for r in before)  # untouched

    report = execute_sweep(bigger, out, client, fmu_hash, task=counting_task(count_dir))
    assert (report.skipped, report.ran) == (5, 0) and sum(executions(count_dir).values()) == 5
    assert len(rows(out)) == 5


def test_torn_leftovers_are_cleaned_and_a_torn_journal_line_is_redone(tmp_path, client, fmu_hash):
    """The state a SIGKILL can leave: a journal whose last line is torn, temporary files."""
    done, count_dir = tmp_path / "done", tmp_path / "count"
    count_dir.mkdir()
    sweep = load_sweep(write(tmp_path / "s.toml", "[base]\nt_end = 0.2\n[grid]\nw0 = [0.1, 0.2]\n"))
    execute_sweep(sweep, done, client, fmu_hash)
    kept, torn = ({r["id"]: r for r in read_records(done)}[i] for i, _ in sweep.runs)
    out = tmp_path / "out"
    (out / "journal").mkdir(parents=True)
    (out / "sweep.json").write_bytes((done / "sweep.json").read_bytes())
    (out / "journal" / "000001.jsonl").write_text(json.dumps(kept) + "\n" + json.dumps(torn)[:60])
    (out / "journal" / f".{torn['id']}.x1.part").write_text("{")
    (out / ".results.csv.x2.part").write_text("id,sta")
    report = execute_sweep(sweep, out, client, fmu_hash, task=counting_task(count_dir))
    assert report.ran == 1 and list(executions(count_dir)) == [torn["id"]]
    assert not list(out.rglob("*.part")) and len(rows(out)) == 2 and not list((out / "journal").iterdir())
    assert {r["id"]: r for r in read_records(out)}[kept["id"]] == kept


def test_failed_runs_are_recorded_and_the_sweep_goes_on(tmp_path, client, fmu_hash):
    out, count_dir = tmp_path / "out", tmp_path / "count"
    count_dir.mkdir()
    sweep = load_sweep(write(tmp_path / "s.toml", "[base]\nt_end = 1.0\n[grid]\nw0 = [0.1, 0.2, 0.3]\n"
                             "[grid.params]\nK = [10000, 1e9]\n"))  # K = 1e9: non-finite within 0.04 s
    raising = sweep.runs[0][0]
    report = execute_sweep(sweep, out, client, fmu_hash, task=counting_task(count_dir, fail_ids={raising}))
    assert report.counts == {"ok": 2, "diverged": 3, "failed": 1} and report.failed == 4
    by_id = {r["id"]: r for r in rows(out)}
    assert len(by_id) == 6
    assert by_id[raising]["status"] == "failed" and by_id[raising]["message"] == "RuntimeError: injected failure"
    for identity, scenario in sweep.runs:
        if scenario.params["K"] == 1e9:
            assert by_id[identity]["status"] == "diverged" and "non-finite at t = " in by_id[identity]["message"]
            assert by_id[identity]["final_z"] == "" or by_id[identity]["overshoot_pct"] == ""
        elif identity != raising:
            assert by_id[identity]["status"] == "ok" and float(by_id[identity]["final_z"]) > 0
    rerun = execute_sweep(sweep, out, client, fmu_hash)
    assert rerun.ran == 0  # a failed run is finished: its failure is a result


def test_cli_sweep_prints_a_summary_and_exits_1_on_a_diverged_run(tmp_path, capsys, client, fmu_dir):
    sweep = write(tmp_path / "s.toml", "[base]\nt_end = 1.0\n[base.params]\n'plant.kd1' = 0\n'plant.kd2' = 0\n"
                  "[grid.params]\nK = [10000, 1e9]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--scheduler", client.scheduler.address, "--fmu-dir", str(fmu_dir),
                 "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "params.K" in text and "diverged" in text and "2 runs (2 grid points)" in text
    assert {r["status"] for r in rows(out)} <= {"ok", "diverged"} and len(rows(out)) == 2


def test_a_sweep_with_fmi3_gives_the_native_fmi2_results(tmp_path, client, native_fmu_dir, native3_fmu_dir, capsys):
    """fmi = 3 in a sweep file, or --fmi 3, runs every run with the native FMI 3.0 FMUs, which reach the workers
    as a kind of their own: the same numbers to the last bit as the native FMI 2.0 FMUs (the two kinds compute
    the same trajectories, tests/test_fmi3.py).  FMI 2.0 runs keep their ids; FMI 3.0 runs have ids of their own,
    and a batch never mixes the two."""
    address = client.scheduler.address
    grid = "[grid]\nspecies = ['hawkmoth', 'hoverfly']\nw0 = [0.2, -0.2]\n"
    in_file = write(tmp_path / "three.toml", "[base]\nt_end = 0.5\nfmi = 3\n" + grid)
    fmi2_file = write(tmp_path / "two.toml", "[base]\nt_end = 0.5\nnative = true\n" + grid)
    found = []
    for sweep, options in ((in_file, []), (fmi2_file, ["--fmi", "3"])):
        out = tmp_path / f"out-{len(found)}"
        assert main(["sweep", str(sweep), *options, "--scheduler", address, "--fmu-dir", str(native3_fmu_dir),
                     "--out", str(out)]) == 0
        found.append({r["id"]: r for r in read_records(out)})
    assert found[0].keys() == found[1].keys() and len(found[0]) == 4
    for identity, record in found[0].items():
        options = {k: v for k, v in record["scenario"].items() if k != "fmi"}
        assert record["scenario"]["fmi"] == 3 and record["status"] == "ok"
        fmi2 = Scenario(**options)
        assert fmi2.fmi == 2 and fmi2.native and run_id(fmi2) != identity
        _, direct = run(fmi2, native_fmu_dir)
        assert all(record["summary"][k] == direct[k] for k in ("final_z", "peak_z", "overshoot_pct", "steps"))
    assert {run_id(s) for _, s in load_sweep(fmi2_file).runs} == {
        run_id(Scenario(t_end=0.5, native=True, species=n, w0=w))
        for n in ("hawkmoth", "hoverfly") for w in (0.2, -0.2)}
    assert batch_group(Scenario(native=True)) != batch_group(Scenario(fmi=3))
    bad = tmp_path / "bad"  # FMI 2.0 FMUs given for an FMI 3.0 sweep: one line, nothing written
    assert main(["sweep", str(in_file), "--scheduler", address, "--fmu-dir", str(native_fmu_dir),
                 "--out", str(bad)]) == 2
    error = capsys.readouterr().err
    assert "is an FMI 2.0 FMU; FMI 3.0 FMUs are asked for" in error and error.count("\n") == 1 and not bad.exists()


def test_a_sweep_with_a_tolerance_and_derivatives_runs_what_run_runs(tmp_path, client, native_fmu_dir):
    """--tolerance and --tolerance-derivatives reach every run of a sweep: each record is the adaptive run
    with the FMUs' derivatives, its summary that of the same scenario run directly."""
    sweep = write(tmp_path / "s.toml", "[base]\nt_end = 0.2\nwiring = 'tau'\nnative = true\n[grid]\nw0 = [0.1, 0.2]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--tolerance", "1e-3", "--tolerance-derivatives", "--scheduler",
                 client.scheduler.address, "--fmu-dir", str(native_fmu_dir), "--out", str(out)]) == 0
    records = list(read_records(out))
    assert len(records) == 2
    for record in records:
        scenario = Scenario(**record["scenario"])
        assert scenario.tolerance == 1e-3 and scenario.tolerance_derivatives and record["status"] == "ok"
        _, direct = run(scenario, native_fmu_dir)
        assert all(record["summary"][k] == direct[k] for k in ("final_z", "peak_z", "steps"))


# --- killed mid-sweep --------------------------------------------------------------------------------

def _start_sweep(sweep, out, fmu_dir):
    return subprocess.Popen([sys.executable, "-m", "hoverfmu.cosim.cli", "sweep", str(sweep), "--workers", "2",
                             "--fmu-dir", str(fmu_dir), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _finished(out):
    return len(finished(out))


def _wait_for_runs(process, out, n, timeout=120):
    deadline = time.monotonic() + timeout
    while _finished(out) < n:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the sweep did not start"
        time.sleep(0.005)


def _assert_store_is_whole(out, total):
    records = list(read_records(out))
    assert len({r["id"] for r in records}) == len(records) == _finished(out)  # none twice
    assert {r["status"] for r in records} <= {"ok"}
    if (out / "results.csv").exists():
        table = rows(out)
        assert all(None not in r.values() and len(r) == len(table[0]) for r in table)
        assert len(table) <= total


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_killed_sweep_loses_nothing_and_the_rerun_completes_it(tmp_path, native_fmu_dir, how):
    """Native FMUs at 2.5e-4 s: a run of 10 s is about 0.1 s of loop, so the kill after two of the 16 runs
    comes while most are left, and the rerun is cheap (the store and the resume do not depend on the kind)."""
    total = 16
    # On a loaded machine this process may not run again before a short sweep has finished: then the kill
    # came too late to test anything, and the sweep is made once four times longer (the rerun only runs
    # what is left, so the short sweep keeps the test cheap where it can)
    for t_end in (10.0, 40.0):
        sweep = write(tmp_path / "s.toml", f"[base]\nt_end = {t_end}\nstep = 2.5e-4\nnative = true\n[grid]\n"
                      "w0 = [0.1, 0.2, 0.3, -0.1]\nspecies = ['hawkmoth', 'hoverfly', 'cranefly', 'bumblebee']\n")
        out = tmp_path / f"out-{t_end:g}"
        process = _start_sweep(sweep, out, native_fmu_dir)
        _wait_for_runs(process, out, 2)
        children = psutil.Process(process.pid).children(recursive=True)
        process.send_signal(how)
        code = process.wait(timeout=60)
        if not (code == 0 and _finished(out) == total):
            break
    assert code == (-signal.SIGKILL if how == signal.SIGKILL else 130)
    _, alive = psutil.wait_procs(children, timeout=30)  # worker processes go with their parent
    for orphan in alive:
        orphan.kill()
    assert not alive, "worker processes outlived the killed sweep"
    done = _finished(out)
    assert 2 <= done < total, "the kill came too late to test anything"
    _assert_store_is_whole(out, total)
    if how == signal.SIGINT:
        return  # the store is whole as after SIGKILL; resuming it is the SIGKILL case's (a cluster start less)

    rerun = subprocess.run([sys.executable, "-m", "hoverfmu.cosim.cli", "sweep", str(sweep), "--workers", "2",
                            "--fmu-dir", str(native_fmu_dir), "--out", str(out)], capture_output=True, text=True,
                           timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{done} were already done, {total - done} ran now" in rerun.stdout
    table = rows(out)
    assert len(table) == total and len({r["id"] for r in table}) == total
    assert {r["status"] for r in table} == {"ok"} and not list(out.rglob("*.part"))
    # as an uninterrupted run: the same numbers to the last bit
    records = {r["id"]: r for r in read_records(out)}
    for record in (records[table[0]["id"]], records[table[-1]["id"]]):
        _, direct = run(Scenario(**record["scenario"]), native_fmu_dir)
        assert all(record["summary"][k] == direct[k] for k in ("final_z", "peak_z", "overshoot_pct", "steps"))


def test_fmu_plugin_writes_the_files_once_and_refuses_another_runtime(tmp_path):
    from types import SimpleNamespace

    from hoverfmu.cosim.studies.dask_runner import FmuPlugin

    files = {"pythonfmu/A.fmu": b"one", "pythonfmu/B.fmu": b"two", "native/A.fmu": b"three"}
    plugin = FmuPlugin(files)
    worker = SimpleNamespace(address="tcp://w:1", local_directory=str(tmp_path))
    plugin.setup(worker)
    plugin.setup(worker)  # a second set-up (a re-registration) finds them there
    folder = tmp_path / f"hoverfmu-fmus-{content_hash(files)}"
    assert {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*.fmu")} == files
    assert [p.name for p in tmp_path.iterdir()] == [folder.name]  # no staging folder left
    plugin.needs = ("3.99", "linux", "x86_64")
    with pytest.raises(RuntimeError, match="the FMUs need Python 3.99"):
        plugin.setup(SimpleNamespace(address="tcp://w:2", local_directory=str(tmp_path / "other")))
    native_only = FmuPlugin({"native/A.fmu": b"three"})
    native_only.needs = ("3.99", "linux", "x86_64")
    (tmp_path / "native").mkdir()
    # no Python needed
    native_only.setup(SimpleNamespace(address="tcp://w:3", local_directory=str(tmp_path / "native")))
