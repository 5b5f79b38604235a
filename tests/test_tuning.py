"""hoverfmu tune-pid: the cost, the seeded search on Dask, and its outputs."""

import json

import numpy as np
import pytest

from hoverfmu.cosim import run
from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.cli import main
from hoverfmu.cosim.studies.tuning import PidCost, failure_cost, pid_scenario, tune_pid

TINY = dict(species="hawkmoth", w0=0.2, t_end=1.0, step=2e-3, popsize=4, maxiter=2, check_t_end=1.0)




@pytest.fixture(scope="module")
def tiny(client, fmu_hash):
    return tune_pid(client, fmu_hash, seed=3, **TINY)


def test_cost_is_the_sum_over_communication_steps(client, fmu_hash, fmu_dir):
    cost = PidCost("hawkmoth", 0.2, 1.0, 2e-3, fmu_hash)
    on_worker = client.submit(cost, np.array(paper.HAND_TUNED_PID), pure=False).result()
    result, _ = run(pid_scenario("hawkmoth", 0.2, 1.0, 2e-3, paper.HAND_TUNED_PID), fmu_dir)
    z = result.column("z")
    assert len(z) == 501  # every communication step, both ends
    assert on_worker == pytest.approx(np.sum((0.1 - z) ** 2), rel=1e-12)  # same code, another process


def test_failed_runs_cost_more_than_any_completed_one_and_earlier_failures_more(client, fmu_hash):
    base = failure_cost(1.0, 2e-3)
    assert base > 10 * 501 * 1000.0 ** 2  # every sample at the divergence bound, times 10
    assert failure_cost(1.0, 2e-3, 0.0) == 2 * base and failure_cost(1.0, 2e-3, 1.0) == base
    assert failure_cost(1.0, 2e-3, 0.2) > failure_cost(1.0, 2e-3, 0.6) > base
    cost = PidCost("hawkmoth", 0.2, 1.0, 2e-3, fmu_hash)
    diverging = client.submit(cost, np.array(paper.GA_BOUNDS[1]), pure=False).result()  # the largest gains
    assert base < diverging < 2 * base


def test_same_seed_gives_identical_gains(client, fmu_hash, tiny):
    again = tune_pid(client, fmu_hash, seed=3, **TINY)
    assert again.gains == tiny.gains and again.cost == tiny.cost
    assert np.array_equal(np.array(again.evaluations), np.array(tiny.evaluations))
    other = tune_pid(client, fmu_hash, seed=4, **TINY)
    assert other.gains != tiny.gains  # the seed is used


def test_search_record_is_consistent(tiny):
    evaluations = np.array(tiny.evaluations)
    population = 4 * 3
    assert tiny.nfev == len(evaluations) == population * (2 + 1) and tiny.nit == 2
    assert np.all(evaluations[:, 1:4] >= paper.GA_BOUNDS[0]) and np.all(evaluations[:, 1:4] <= paper.GA_BOUNDS[1])
    assert tiny.cost == evaluations[:, 4].min()
    assert tiny.gains == tuple(evaluations[np.argmin(evaluations[:, 4]), 1:4])
    best = np.array(tiny.history)[:, 2]
    assert len(best) == 3 and np.all(np.diff(best) <= 0) and best[-1] == tiny.cost
    assert set(tiny.checks) == {"found", "paper"}
    assert tiny.checks["found"]["cost"] == tiny.cost  # the check recomputes the same cost


def test_cli_tune_pid_writes_gains_history_and_plot(tmp_path, fmu_dir, capsys):
    out = tmp_path / "out"
    code = main(["tune-pid", "--species", "hawkmoth", "--t-end", "0.5", "--step", "2e-3", "--popsize", "2",
                 "--maxiter", "1", "--workers", "2", "--fmu-dir", str(fmu_dir), "--out", str(out)])
    best = json.loads((out / "best_gains.json").read_text())
    # seed 0 with these bounds: some candidates complete their 0.5 s runs, so the search found gains (exit 0)
    assert best["cost"] < failure_cost(0.5, 2e-3) and code == 0
    assert set(best) >= {"kp", "ki", "kd", "cost", "cost_definition", "settings", "checks", "nfev"}
    assert best["settings"]["population"] == 6 and best["nfev"] == 12
    assert best["checks"]["paper"]["t_end"] == 20.0 and best["checks"]["paper"]["gains"]["kp"] == 8.912e-02
    history = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1, ndmin=2)
    assert history.shape == (2, 7)
    assert (out / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "kp = " in capsys.readouterr().out


@pytest.mark.parametrize("arguments", [["--species", "moth"], ["--t-end", "-1"], ["--popsize", "0"],
                                       ["--maxiter", "x"], ["--seed", "-1"], ["--step", "0"],
                                       ["--t-end", "1", "--step", "0.3"], ["--fmu-dir", "/nonexistent"]])
def test_cli_tune_pid_bad_input(tmp_path, capsys, arguments):
    if "--species" not in arguments:
        arguments = ["--species", "hawkmoth", *arguments]
    out = tmp_path / "out"
    assert main(["tune-pid", *arguments, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    assert not out.exists()
