"""hoverfmu tune-pid: the cost, the evaluation on loaded FMUs, the seeded GA on Dask, early stopping, resuming
(the search is hoverfmu.cosim.studies.search's, the same for hoverfmu tune)."""

import json
import shutil
from contextlib import contextmanager

import numpy as np
import pytest

from hoverfmu.cosim import run
from hoverfmu.cosim.cli import main
from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.studies import search, tuning
from hoverfmu.cosim.studies.search import failure_cost
from hoverfmu.cosim.studies.tuning import PidCost, pid_scenario, tune_pid
from hoverfmu.fmus.kinds import FmuKind

TINY = dict(species="hawkmoth", w0=0.2, t_end=1.0, step=2e-3, popsize=4, maxiter=2, stall=50, check_t_end=1.0)
NATIVE = dict(species="hawkmoth", w0=0.2, t_end=1.0, step=2.5e-4, popsize=8, maxiter=6, stall=50, check_t_end=1.0,
              kind=FmuKind.NATIVE)
"""Native, 4000 steps a run: the loop's progress points (every 1000 steps) let early stopping act; seed 2 makes
the population complete its runs by generation 2, so that candidates are stopped (measured: 10 of 56)."""


@pytest.fixture(scope="module")
def tiny(client, fmu_hash):
    return tune_pid(client, fmu_hash, seed=3, **TINY)


@pytest.fixture(scope="module")
def native_hash(client, native_fmu_dir):
    from hoverfmu.cosim.studies.dask_runner import read_fmus, ship_fmus

    return ship_fmus(client, read_fmus(native_fmu_dir, ("native",)))


@pytest.fixture(scope="module")
def native_tuned(client, native_hash):
    return tune_pid(client, native_hash, seed=2, **NATIVE)


def test_cost_is_the_sum_over_communication_steps(client, fmu_hash, fmu_dir):
    cost = PidCost("hawkmoth", 0.2, 1.0, 2e-3, fmu_hash)
    on_worker = client.submit(cost, np.array(paper.HAND_TUNED_PID), pure=False).result()
    result, _ = run(pid_scenario("hawkmoth", 0.2, 1.0, 2e-3, paper.HAND_TUNED_PID), fmu_dir)
    z = result.column("z")
    assert len(z) == 501  # every communication step, both ends
    assert on_worker == np.sum((0.1 - z) ** 2)  # bit for bit: the same z, summed the same way


def test_failed_runs_cost_more_than_any_completed_one_and_earlier_failures_more(client, fmu_hash):
    base = failure_cost(1.0, 2e-3)
    assert base > 10 * 501 * 1000.0 ** 2  # every sample at the divergence bound, times 10
    assert failure_cost(1.0, 2e-3, 0.0) == 2 * base and failure_cost(1.0, 2e-3, 1.0) == base
    assert failure_cost(1.0, 2e-3, 0.2) > failure_cost(1.0, 2e-3, 0.6) > base
    cost = PidCost("hawkmoth", 0.2, 1.0, 2e-3, fmu_hash)
    diverging = client.submit(cost, np.array(paper.GA_BOUNDS[1]), pure=False).result()  # the largest gains
    assert base < diverging < 2 * base


@pytest.mark.parametrize("kind", ["pythonfmu", "native"])
def test_loaded_fmus_give_the_numbers_of_fresh_ones(kind, fmu_dir, native_fmu_dir):
    """One worker's FMUs serve candidate after candidate (a new instance each): each cost equals the cost of a
    fresh co-simulation, also after a diverged and after a stopped run."""
    from hoverfmu.cosim.hover.fmu_store import fmu_paths

    native = kind == "native"
    paths = fmu_paths(native_fmu_dir if native else fmu_dir, kind=FmuKind(kind))
    case = PidCost("hawkmoth", 0.2, 0.5, 2.5e-4, "unused", FmuKind(kind))  # 2000 steps: one progress point
    sequence = [(paper.GA_PID_GAINS["hawkmoth"], np.inf), (paper.GA_BOUNDS[1], np.inf),  # diverges at 0.02 s
                (paper.HAND_TUNED_PID, 1e-3), (paper.GA_PID_GAINS["hawkmoth"], np.inf), (paper.HAND_TUNED_PID, np.inf)]
    outcomes = [search.evaluate_candidate(case, paths, gains, threshold) for gains, threshold in sequence]
    assert [o[1] for o in outcomes] == ["completed", "failed", "stopped", "completed", "completed"]
    for (gains, _), (cost, outcome, _, share) in zip(sequence, outcomes):
        result, summary = run(pid_scenario("hawkmoth", 0.2, 0.5, 2.5e-4, gains, FmuKind(kind)),
                              native_fmu_dir if native else fmu_dir)
        full = (np.sum((0.1 - result.column("z")) ** 2) if summary["status"] == "ok"
                else failure_cost(0.5, 2.5e-4, summary["failed_at_s"]))
        if outcome == "stopped":
            assert 1e-3 < cost < full and share == 0.5  # a lower bound, past the threshold at the progress point
        else:
            assert cost == full and share == (1.0 if outcome == "completed" else summary["failed_at_s"] / 0.5)
    assert outcomes[0][0] == outcomes[3][0]


def test_same_seed_gives_identical_gains(client, fmu_hash, tiny):
    again = tune_pid(client, fmu_hash, seed=3, **TINY)
    assert again.gains == tiny.gains and again.cost == tiny.cost
    assert np.array_equal(np.array(again.evaluations), np.array(tiny.evaluations))
    other = tune_pid(client, fmu_hash, seed=4, **TINY)
    assert other.gains != tiny.gains  # the seed is used


def test_search_record_is_consistent(tiny):
    evaluations = np.array(tiny.evaluations)
    assert tiny.nfev == len(evaluations) == 4 * (2 + 1) and tiny.nit == 2  # 4 initial, 4 offspring a generation
    assert tiny.message == "stopped: 2 generations"
    assert np.all(evaluations[:, 1:4] >= paper.GA_BOUNDS[0]) and np.all(evaluations[:, 1:4] <= paper.GA_BOUNDS[1])
    assert tiny.cost == evaluations[:, 4].min()
    assert tiny.gains == tuple(evaluations[np.argmin(evaluations[:, 4]), 1:4])
    best = np.array(tiny.history)[:, 2]
    assert len(best) == 3 and np.all(np.diff(best) <= 0) and best[-1] == tiny.cost
    assert set(tiny.checks) == {"found", "paper"}
    assert tiny.checks["found"]["cost"] == tiny.cost  # the check recomputes the same cost


def test_early_stopping_changes_no_decision(client, native_hash, native_tuned):
    """The same search without early stopping: the same candidates in every generation, the same costs for
    every candidate not stopped, the same best; the stopped ones' logged costs are lower bounds."""
    full = tune_pid(client, native_hash, seed=2, early_stop=False, **NATIVE)
    stopped, unstopped = np.array(native_tuned.evaluations), np.array(full.evaluations)
    was_stopped = stopped[:, 5] == search.OUTCOMES.index("stopped")
    assert was_stopped.sum() >= 5  # the case exercises the stopping (measured: 10)
    assert not np.any(unstopped[:, 5] == search.OUTCOMES.index("stopped"))
    assert np.array_equal(stopped[:, :4], unstopped[:, :4])
    assert np.array_equal(stopped[~was_stopped, 4], unstopped[~was_stopped, 4])
    assert np.all(stopped[was_stopped, 4] < unstopped[was_stopped, 4])
    assert (native_tuned.gains, native_tuned.cost) == (full.gains, full.cost)
    # and each stopped candidate could not have survived: its full cost is above its generation's threshold
    population = {0: unstopped[unstopped[:, 0] == 0, 4]}
    for generation in range(1, NATIVE["maxiter"] + 1):
        rows = unstopped[unstopped[:, 0] == generation]
        worst = np.max(population[generation - 1])
        assert np.all(rows[was_stopped[unstopped[:, 0] == generation], 4] > worst)
        population[generation] = np.sort(np.concatenate([population[generation - 1], rows[:, 4]]))[:NATIVE["popsize"]]


def test_a_tuning_with_the_fmi3_fmus_gives_the_native_fmi2_result(client, native3_fmu_dir, native_tuned):
    """The native FMI 3.0 FMUs compute the FMI 2.0 ones' trajectories bit for bit, so the same seeded search
    evaluates the same candidates to the same costs and ends with the same gains."""
    from hoverfmu.cosim.studies.dask_runner import read_fmus, ship_fmus

    fmu_hash = ship_fmus(client, read_fmus(native3_fmu_dir, ("native-fmi3",)))
    fmi3 = tune_pid(client, fmu_hash, seed=2, **{**NATIVE, "kind": FmuKind.NATIVE_FMI3})
    assert np.array_equal(np.array(fmi3.evaluations), np.array(native_tuned.evaluations))
    assert (fmi3.gains, fmi3.cost) == (native_tuned.gains, native_tuned.cost) and fmi3.settings["fmi"] == 3
    assert "fmi" not in native_tuned.settings  # an FMI 2.0 tuning's settings, hence its checkpoints, as they were


def test_cli_tune_pid_with_fmi3_refuses_fmi2_fmus(tmp_path, capsys, native_fmu_dir):
    out = tmp_path / "out"
    assert main(["tune-pid", "--species", "hawkmoth", "--fmi", "3", "--fmu-dir", str(native_fmu_dir),
                 "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert "is an FMI 2.0 FMU; FMI 3.0 FMUs are asked for" in error and error.count("\n") == 1 and not out.exists()


class Interrupted(Exception):
    pass


def test_an_interrupted_tuning_resumes_to_the_same_result(client, native_hash, native_tuned, tmp_path):
    """Interrupted after any generation (its checkpoint, written atomically, is what a Ctrl-C or a SIGKILL at
    any later moment leaves), a tuning started again finishes with the uninterrupted result, bit for bit."""
    checkpoint = tmp_path / "checkpoint.pkl"
    saved = []

    def keep_each(state):
        saved.append(tmp_path / f"generation-{state.generation}.pkl")
        shutil.copy(checkpoint, saved[-1])
        if state.generation == 2:
            raise Interrupted
    with pytest.raises(Interrupted):
        tune_pid(client, native_hash, seed=2, checkpoint=checkpoint, on_generation=keep_each, **NATIVE)
    assert len(saved) == 3 and not list(tmp_path.glob(".*.part"))  # no temporary left behind
    for copy in (saved[0], saved[2]):  # after the initial population, and after the last generation run
        shutil.copy(copy, checkpoint)
        resumed = tune_pid(client, native_hash, seed=2, checkpoint=checkpoint, **NATIVE)
        assert resumed.resumed_at == int(copy.stem.split("-")[1])
        assert np.array_equal(np.array(resumed.evaluations), np.array(native_tuned.evaluations))
        assert resumed.history == native_tuned.history and resumed.gains == native_tuned.gains
    finished = tune_pid(client, native_hash, seed=2, checkpoint=checkpoint, **NATIVE)  # nothing left to run
    assert finished.resumed_at == NATIVE["maxiter"] and finished.gains == native_tuned.gains
    other = tune_pid(client, native_hash, seed=3, checkpoint=checkpoint, **NATIVE)  # other settings: afresh
    assert other.resumed_at is None and other.gains != native_tuned.gains


@contextmanager
def named_as_before_the_search_module():
    """SearchState and GeneticSearch pickled under the names they had in tuning.py (a checkpoint of then)."""
    classes = ((search.SearchState, "_State"), (search.GeneticSearch, "GeneticSearch"))
    saved = [(cls, cls.__module__, cls.__qualname__) for cls, _ in classes]
    try:
        for cls, name in classes:
            cls.__module__, cls.__qualname__ = tuning.__name__, name
            setattr(tuning, name, cls)
        yield
    finally:
        for (cls, module, qualname), (_, name) in zip(saved, classes):
            cls.__module__, cls.__qualname__ = module, qualname
            delattr(tuning, name)


def test_a_checkpoint_of_an_earlier_hoverfmu_resumes(client, native_hash, native_tuned, tmp_path):
    """A checkpoint written before the search had a module of its own names its classes in tuning.py
    (tuning._State, tuning.GeneticSearch): it resumes to the uninterrupted result all the same."""
    checkpoint = tmp_path / "checkpoint.pkl"

    def stop(state):
        if state.generation == 1:
            raise Interrupted
    with named_as_before_the_search_module(), pytest.raises(Interrupted):
        tune_pid(client, native_hash, seed=2, checkpoint=checkpoint, on_generation=stop, **NATIVE)
    assert b"_State" in checkpoint.read_bytes() and not hasattr(tuning, "_State")
    resumed = tune_pid(client, native_hash, seed=2, checkpoint=checkpoint, **NATIVE)
    assert resumed.resumed_at == 1
    assert np.array_equal(np.array(resumed.evaluations), np.array(native_tuned.evaluations))


def test_differential_evolution_resumes_and_stops_early_without_changing_a_decision(client, native_hash, tmp_path):
    """--algorithm de: the same search with and without early stopping (the stopped trials could not have
    entered the population), and resumed from its checkpoint after generation 2 to the same record."""
    checkpoint = tmp_path / "checkpoint.pkl"

    def stop(state):
        if state.generation == 2:
            raise Interrupted
    with pytest.raises(Interrupted):
        tune_pid(client, native_hash, seed=2, algorithm="de", checkpoint=checkpoint, on_generation=stop, **NATIVE)
    resumed = tune_pid(client, native_hash, seed=2, algorithm="de", checkpoint=checkpoint, **NATIVE)
    full = tune_pid(client, native_hash, seed=2, algorithm="de", early_stop=False, **NATIVE)
    stopped, unstopped = np.array(resumed.evaluations), np.array(full.evaluations)
    was_stopped = stopped[:, 5] == search.OUTCOMES.index("stopped")
    # DE searches log10 gains by default
    assert resumed.resumed_at == 2 and resumed.settings["algorithm"] == search.search_name("de", "log")
    assert was_stopped.sum() >= 5  # the case exercises the stopping (measured: 17 of 56)
    assert np.array_equal(stopped[:, :4], unstopped[:, :4])
    assert np.array_equal(stopped[~was_stopped, 4], unstopped[~was_stopped, 4])
    assert (resumed.gains, resumed.cost) == (full.gains, full.cost)


def test_tune_and_tune_pid_evaluate_through_the_same_loop(client, native_hash):
    """The PID's gains as the named parameters of ``tune`` cost what ``tune-pid`` makes of them: one evaluation
    loop, the case giving each candidate's run."""
    from hoverfmu.cosim.studies.parameter_tuning import ParameterCost

    names = tuple(f"controller.{name}" for name in tuning.GAIN_NAMES)
    scenario = pid_scenario("hawkmoth", 0.2, 0.5, 2.5e-4, paper.HAND_TUNED_PID, FmuKind.NATIVE)
    cases = (PidCost("hawkmoth", 0.2, 0.5, 2.5e-4, native_hash, FmuKind.NATIVE),
             ParameterCost(scenario.to_dict(), names, 0.1, native_hash))
    candidates = [paper.GA_PID_GAINS["hawkmoth"], paper.GA_BOUNDS[1], paper.HAND_TUNED_PID]
    thresholds = [np.inf, np.inf, 1e-3]
    pid, generic = (client.submit(search.evaluate_batch, case, candidates, thresholds, pure=False).result()
                    for case in cases)
    assert [row[:4] for row in pid] == [row[:4] for row in generic]
    assert [row[1] for row in pid] == ["completed", "failed", "stopped"]


def test_the_stall_rule_stops_the_search(client, native_hash):
    result = tune_pid(client, native_hash, seed=2, **{**NATIVE, "maxiter": 40, "stall": 2})
    best = np.array(result.history)[:, 2]
    assert result.message.startswith("stopped: no improvement in 2 generations") and result.nit < 40
    stall = 0
    for generation in range(1, len(best)):  # the stopping generation: the first with two in a row not improving
        stall = 0 if best[generation] < best[generation - 1] * (1 - search.STALL_TOLERANCE) else stall + 1
        if stall == 2:
            break
    assert generation == result.nit == len(best) - 1


def test_cli_tune_pid_writes_gains_history_and_plot(tmp_path, fmu_dir, capsys):
    out = tmp_path / "out"
    code = main(["tune-pid", "--species", "hawkmoth", "--t-end", "0.5", "--step", "2e-3", "--popsize", "3",
                 "--maxiter", "1", "--seed", "2", "--workers", "2", "--fmu-dir", str(fmu_dir), "--out", str(out)])
    best = json.loads((out / "best_gains.json").read_text())
    # seed 2 with these bounds: a candidate completes its 0.5 s run (measured: 1 of 6), so gains are found (exit 0)
    assert best["cost"] < failure_cost(0.5, 2e-3) and code == 0
    assert set(best) >= {"kp", "ki", "kd", "cost", "cost_definition", "settings", "checks", "evaluations"}
    settings = best["settings"]  # of the default search, CMA-ES
    assert settings["popsize"] == 3 and best["evaluations"] == 6 and settings["stall"] == search.CMAES_BUDGET.stall
    assert best["checks"]["paper"]["t_end"] == 20.0 and best["checks"]["paper"]["gains"]["kp"] == 8.912e-02
    history = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1, ndmin=2)
    assert history.shape == (2, 8)
    assert (out / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / "checkpoint.pkl").is_file()
    assert "kp = " in capsys.readouterr().out


@pytest.mark.parametrize("arguments", [["--species", "moth"], ["--t-end", "-1"], ["--popsize", "0"],
                                       ["--popsize", "1"], ["--stall", "0"], ["--maxiter", "x"], ["--seed", "-1"],
                                       ["--step", "0"], ["--t-end", "1", "--step", "0.3"],
                                       ["--fmu-dir", "/nonexistent"]])
def test_cli_tune_pid_bad_input(tmp_path, capsys, arguments):
    if "--species" not in arguments:
        arguments = ["--species", "hawkmoth", *arguments]
    out = tmp_path / "out"
    assert main(["tune-pid", *arguments, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    assert not out.exists()


def test_cli_tune_writes_best_values_history_and_plot(tmp_path, native_fmu_dir, capsys):
    out = tmp_path / "out"
    code = main(["tune", "--species", "hawkmoth", "--controller", "es", "--t-end", "0.5", "--native",
                 "--tune", "controller.K=100:10000", "--popsize", "3", "--maxiter", "1", "--search-seed", "1",
                 "--workers", "2", "--fmu-dir", str(native_fmu_dir), "--out", str(out)])
    best = json.loads((out / "best.json").read_text())
    assert code == (0 if best["cost"] < failure_cost(0.5, 2e-3) else 1)
    assert 100 <= best["controller.K"] <= 10000 and best["evaluations"] == 6 and best["generations"] == 1
    assert best["settings"]["parameters"] == {"controller.K": [100.0, 10000.0]} and best["settings"]["seed"] == 1
    assert np.loadtxt(out / "history.csv", delimiter=",", skiprows=1, ndmin=2).shape == (2, 6)
    assert (out / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / "checkpoint.pkl").is_file()
    printed = capsys.readouterr().out
    assert printed.startswith("controller.K = ") and "  run with them: " in printed


@pytest.mark.parametrize("arguments", [["--tune", "controller.K=1:2", "--tune", "controller.K=3:4"],
                                       ["--tune", "controller.K=1:2", "--fmi", "3"],
                                       ["--tune", "controller.K=1:2", "--search-seed", "-1"],
                                       ["--tune", "controller.K=2:1"], ["--tune", "controller.nothing=1:2"]])
def test_cli_tune_bad_input(tmp_path, capsys, native_fmu_dir, arguments):
    out = tmp_path / "out"
    command = ["tune", "--controller", "es", "--native", "--fmu-dir", str(native_fmu_dir), "--workers", "1"]
    assert main([*command, *arguments, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("hoverfmu: error: ") and error.count("\n") == 1, error
    assert not out.exists()


def synthetic(target):
    """An evaluator of the searches' kind without a simulation: the squared distance in log10 values from
    ``target``, every run completed."""
    def evaluate(candidates, thresholds):
        return [(float(np.sum((np.log10(c) - np.log10(target)) ** 2)), "completed", None, 1.0, 0.0, 0.0)
                for c in candidates]
    return evaluate


@pytest.mark.parametrize("algorithm", ["ga", "de", "cmaes"])
def test_searches_in_log_gains_spread_their_candidates_over_the_decades(algorithm):
    """Drawn in log10 gains, about half of the initial candidates have kp in the bottom two of the bounds' four
    decades; drawn in the gains themselves (the authors' GA), about 1 %."""
    def initial(space):
        state = search.SearchState({}, search.new_search(algorithm, space, 50, 0, paper.GA_BOUNDS))
        state.advance(synthetic(paper.GA_PID_GAINS["cranefly"]), search.Budget(50, 1, 1), early_stop=True)
        return np.array([e[1:4] for e in state.evaluations])
    log, linear = initial("log"), initial("linear")
    assert np.all(log >= paper.GA_BOUNDS[0]) and np.all(log <= paper.GA_BOUNDS[1])
    assert 15 <= np.sum(log[:, 0] < 5e-3) <= 35 and np.sum(linear[:, 0] < 5e-3) <= 3  # binomial(50, 1/2), (50, 0.01)


def test_cmaes_restarts_converges_and_resumes_bit_for_bit(tmp_path):
    """CMA-ES in log10 gains on a synthetic cost whose minimum is the cranefly's published gains (a corner of
    the bounds): it restarts (IPOP), finds the minimum to 1e-3 decades, and interrupted after generation 5
    resumes from its checkpoint to the uninterrupted record; the seed is used."""
    target = paper.GA_PID_GAINS["cranefly"]
    budget = search.Budget(8, 400, 400, evaluations=1200)
    settings = {"case": "synthetic"}

    def tune(seed, checkpoint=None, on_generation=None):
        return search.run_search(synthetic(target), {**settings, "seed": seed},
                                 lambda: search.new_search("cmaes", "log", 8, seed, paper.GA_BOUNDS), budget,
                                 checkpoint, on_generation=on_generation)
    whole = tune(0)
    assert whole.message.startswith("stopped: ") and "evaluations" in whole.message
    assert 1200 <= len(whole.evaluations) < 1200 + 8 * 2 ** 4 and whole.cost < 3e-6  # sqrt: 1.7e-3 decades
    assert np.max(np.abs(np.log10(whole.values) - np.log10(target))) < 1e-3
    populations = {sum(1 for e in whole.evaluations if e[0] == g) for g in range(whole.generations + 1)}
    assert {8, 16} <= populations  # restarted with a doubled population

    def interrupt(state):
        if state.generation == 5:
            raise Interrupted
    checkpoint = tmp_path / "checkpoint.pkl"
    with pytest.raises(Interrupted):
        tune(0, checkpoint, interrupt)
    resumed = tune(0, checkpoint)
    assert resumed.resumed_at == 5 and resumed.evaluations == whole.evaluations and resumed.values == whole.values
    assert tune(1).evaluations[0] != whole.evaluations[0]


def test_cmaes_alternates_global_and_local_runs_the_same_way_for_a_seed():
    """The restart schedule: a global run from the first Sobol point, then a local run from the best so far (which
    that run found) with the first population, the small step size and the finer stopping step, then a global
    run with twice the population from the next Sobol point; a seed gives the same schedule and candidates
    again, another seed other ones."""
    def schedule(seed):
        state = search.SearchState({}, search.new_search("cmaes", "log", 6, seed, paper.GA_BOUNDS))
        cma, starts = state.search.search, []
        while len(cma.runs) < 3:
            runs = len(cma.runs)
            state.advance(synthetic(paper.GA_PID_GAINS["cranefly"]), search.Budget(6, 10 ** 4, 10 ** 4), False)
            if len(cma.runs) > runs:  # a run started in this generation: from where, and the best so far then
                starts.append((np.array(cma.es.x0, dtype=float), cma.best[1].copy(), cma.es.opts["tolx"]))
        return cma, state.evaluations, starts
    cma, evaluations, starts = schedule(0)
    assert [run[:3] for run in cma.runs] == [("global", 6, search.CmaSearch.SIGMA0),
                                             ("local", 6, search.CmaSearch.SIGMA_LOCAL),
                                             ("global", 12, search.CmaSearch.SIGMA0)]
    assert 0 == cma.runs[0][3] < cma.runs[1][3] < cma.runs[2][3] == len(evaluations)
    (local_start, best, local_tolx), (global_start, _, global_tolx) = starts
    assert np.array_equal(local_start, best) and np.array_equal(global_start, cma.starts[1])
    assert (local_tolx, global_tolx) == (search.CmaSearch.TOLX_LOCAL, search.CmaSearch.TOLX)
    again, other = schedule(0), schedule(1)
    assert again[0].runs == cma.runs and again[1] == evaluations and other[1][0] != evaluations[0]


def test_cmaes_tuning_resumes_to_the_uninterrupted_gains(client, native_hash, tmp_path):
    """tune-pid's default search on the FMUs: interrupted after generation 2 and resumed from its checkpoint, the
    record of an uninterrupted tuning, bit for bit; every candidate within the bounds and run to its end."""
    checkpoint = tmp_path / "checkpoint.pkl"
    budget = dict(NATIVE, maxiter=4)

    def stop(state):
        if state.generation == 2:
            raise Interrupted
    with pytest.raises(Interrupted):
        tune_pid(client, native_hash, seed=2, algorithm="cmaes", checkpoint=checkpoint, on_generation=stop, **budget)
    resumed = tune_pid(client, native_hash, seed=2, algorithm="cmaes", checkpoint=checkpoint, **budget)
    whole = tune_pid(client, native_hash, seed=2, algorithm="cmaes", **budget)
    evaluations = np.array(whole.evaluations)
    assert resumed.resumed_at == 2 and np.array_equal(np.array(resumed.evaluations), evaluations)
    assert (resumed.gains, resumed.cost) == (whole.gains, whole.cost)
    assert whole.settings["algorithm"] == search.search_name("cmaes", "log")
    assert np.all(evaluations[:, 1:4] >= paper.GA_BOUNDS[0]) and np.all(evaluations[:, 1:4] <= paper.GA_BOUNDS[1])
    assert not np.any(evaluations[:, 5] == search.OUTCOMES.index("stopped"))
