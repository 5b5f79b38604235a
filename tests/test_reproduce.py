"""Pieces of `hoverfmu reproduce` (the whole report runs in `make reproduce-quick`, a few minutes)."""

import json

import pytest

from hoverfmu.cosim.hover import paper
from hoverfmu.cosim.studies.reproduce import planner, reproduce, run
from hoverfmu.cosim.studies.reproduce.es_vs_pid import section_es_vs_pid
from hoverfmu.cosim.studies.reproduce.ga_pid import basins, section_ga_pid
from hoverfmu.cosim.studies.reproduce.open_loop import section_open_loop
from hoverfmu.cosim.studies.reproduce.report import Report, difference
from hoverfmu.cosim.studies.reproduce.runners import dask_runner, sequential_runner
from hoverfmu.cosim.studies.reproduce.trajectories import amplitude_step
from hoverfmu.cosim.studies.reproduce.wdot2 import section_wdot2
from hoverfmu.fmus.kinds import FmuKind

SECTIONS = ("section_species", "section_trajectories", "section_open_loop", "section_amplitude", "section_es_vs_pid",
            "section_delay_noise", "section_smoothing", "section_eigenvalues", "section_wdot2", "section_beyond",
            "section_light_seeking", "section_pitching")
"""reproduce()'s sections without a tuner (names in its module, ``run``), in the order the report shows them."""


def test_amplitude_step_gives_40_samples_per_cycle():
    assert amplitude_step(26.3) == 5e-4  # 38 ms / 40 = 0.95 ms
    assert amplitude_step(160.0) == 1.25e-4  # hoverfly: 6.25 ms / 40 = 0.156 ms


def test_difference_is_relative_and_blank_without_a_paper_value():
    assert difference(110.0, 100.0) == "+10.0 %"
    assert difference(1.0, None) == "" and difference(float("nan"), 1.0) == ""


def test_wdot2_section_reports_the_published_case_as_diverged(tmp_path):
    report = Report(tmp_path)
    section_wdot2(report, sequential_runner)
    readings = report.results["wdot2_readings"]
    assert readings["as published: J = wdot^2, a = 183.92, K = 0.5"] == "diverged"
    title, paragraphs = report.sections[0]
    assert title.startswith("10.") and "+106.5 1/s" in paragraphs[1]


def record_sections(monkeypatch, seen):
    """Replace every section by one that records (name, report.kind.native) and adds a section titled by its name."""
    for name in SECTIONS:
        def fake(report, *args, name=name):
            seen.append((name, report.kind.native))
            report.add(name.removeprefix("section_"), "text")
        monkeypatch.setattr(run, name, fake)


def test_report_shows_sections_in_the_order_added_and_writes_md_html_json(tmp_path, monkeypatch):
    seen = []
    record_sections(monkeypatch, seen)
    results = reproduce(tmp_path, quick=True, kind=FmuKind.NATIVE)
    assert [name for name, _ in seen] == list(SECTIONS) and all(native for _, native in seen)
    text = (tmp_path / "report.md").read_text()
    headings = [line[3:] for line in text.splitlines() if line.startswith("## ")]
    assert headings == [name.removeprefix("section_") for name in SECTIONS]
    assert "`hoverfmu reproduce --quick --native`" in text and "native (C) FMUs" in text
    stored = json.loads((tmp_path / "results.json").read_text())
    assert stored["quick"] is True and stored["native"] is True
    assert stored["elapsed_s"] == pytest.approx(results["elapsed_s"])
    assert (tmp_path / "report.html").read_text().startswith("<!DOCTYPE html>")


def test_a_report_runs_each_distinct_scenario_once_collecting_what_it_sent_ahead(tmp_path, native_fmu_dir):
    """Report.runs: a scenario two sections show is co-simulated once; one sent ahead (prefetch, at a lower
    priority) is collected, not sent again.  A stand-in for the workers runs the calls here."""
    from hoverfmu.cosim.studies.reproduce.report import Place, co_simulate

    sent, place = [], Place(lambda kind: native_fmu_dir)

    class Workers:
        def submit(self, calls, priority=0):
            sent.extend((function.__name__, priority) for function, _ in calls)
            return [function(place, *args) for function, args in calls]

        def gather(self, futures):
            return futures
    report = Report(tmp_path, kind=FmuKind.NATIVE, workers=Workers())
    first, second = report.scenario(t_end=0.1), report.scenario(t_end=0.1, w0=0.3)
    report.prefetch([(co_simulate, (second,))])
    runs = report.runs([first, second, first])
    assert sent == [("co_simulate", -1), ("co_simulate", 0)]
    assert runs[0] is runs[2] and report.run(first) is runs[0] and len(sent) == 2
    assert runs[1][1]["status"] == "ok" and runs[0][1]["final_z"] != runs[1][1]["final_z"]


@pytest.fixture(scope="module")
def es_vs_pid_native(native_fmu_dir, tmp_path_factory):
    """Section 5 and 5b with the native FMUs, every scenario the runner was given recorded."""
    given = []

    def runner(scenarios, name):
        given.extend(scenarios)
        return sequential_runner(scenarios, name, native_fmu_dir)
    report = Report(tmp_path_factory.mktemp("es_vs_pid"), kind=FmuKind.NATIVE)
    section_es_vs_pid(report, runner)
    return report, given


def test_es_vs_pid_runs_every_scenario_with_the_chosen_kind(es_vs_pid_native):
    report, given = es_vs_pid_native
    assert given and all(s.native for s in given)
    assert [title[:3] for title, _ in report.sections] == ["5. ", "5b."]


def test_the_a160_reading_reproduces_the_published_es_column(es_vs_pid_native):
    report, _ = es_vs_pid_native
    reading = report.results["es_vs_pid_a160"]
    assert set(reading) == {str(w0) for w0 in paper.W0_CASES}
    assert all(set(v) == set(report.results["es_vs_pid"][w0]) for w0, v in reading.items())  # the same fields
    # measured: 9 of the 10 published ES numbers to two decimals (w0 = -0.1: 22.40 % against 22.41 %)
    matches = [round(reading[str(w0)][key], 2) == published
               for w0 in paper.W0_CASES
               for key, published in (("es_overshoot_pct", paper.ES_VS_HAND_PID[w0][0]),
                                      ("es_settling_s", paper.ES_VS_HAND_PID[w0][2]))]
    assert sum(matches) >= 9
    evidence = report.results["es_a160_evidence"]
    # the hover height is the PID's set point 0.1 m (measured 0.0997 m for every w0; 2e-3 covers the ripple)
    assert all(z == pytest.approx(0.1, abs=2e-3) for z in evidence["hover_z_m"].values())
    # a = 159.5 and 160.5 move the overshoot by 0.05-0.22 points: the reading is pinned to 160
    shifts = [abs(evidence["neighbours"][a][str(w0)]["es_overshoot_pct"] - reading[str(w0)]["es_overshoot_pct"])
              for a in ("159.5", "160.5") for w0 in paper.W0_CASES]
    assert min(shifts) > 0.02 and max(shifts) < 0.5


def test_open_loop_section_runs_the_chosen_kind(monkeypatch, tmp_path, native_fmu_dir):
    from hoverfmu.cosim.hover import api

    kinds, real_run = [], api.run

    def recording_run(scenario, fmu_dir=None, progress=None):
        kinds.append(scenario.native)
        return real_run(scenario, native_fmu_dir if scenario.native else fmu_dir, progress)
    monkeypatch.setattr(api, "run", recording_run)
    section_open_loop(Report(tmp_path, kind=FmuKind.NATIVE))
    assert kinds == [True, True]


def test_dask_runner_stores_each_grid_under_its_name_and_keeps_failure_times(client, fmu_hash, tmp_path):
    from hoverfmu.cosim import Scenario
    from hoverfmu.cosim.studies.store import finished

    runner = dask_runner(client, fmu_hash, tmp_path, progress=False)
    scenarios = [Scenario(t_end=1.0, objective="wdot2"), Scenario(t_end=1.0), Scenario(t_end=1.0)]  # one duplicate
    summaries = runner(scenarios, "a-grid")
    assert [s["status"] for s in summaries] == ["diverged", "ok", "ok"]
    assert 0.0 < summaries[0]["failed_at_s"] < 1.0 and summaries[1]["failed_at_s"] is None  # wdot2: ~0.15 s
    assert len(finished(tmp_path / fmu_hash / "a-grid")) == 2
    manifest = json.loads((tmp_path / fmu_hash / "a-grid" / "sweep.json").read_text())
    assert manifest["grid"] == "a-grid" and manifest["runs"] == 2 and manifest["fmu_hash"] == fmu_hash


def tuning_result(cost, paper_cost, ours, theirs, nit=60, message="stopped: no improvement in 50 generations"):
    """A TuningResult as section 6 reads it: costs and the 20 s check runs' summaries."""
    from hoverfmu.cosim.studies.tuning import TuningResult

    def check(gains, cost, settling):
        return {"gains": dict(zip(("kp", "ki", "kd"), gains)), "cost": cost, "t_end": 20.0,
                "summary": {"status": "ok", "overshoot_pct": 30.0, "settling_time_s": settling, "final_z": 0.1}}
    result = TuningResult({"native": True, "step": 2.5e-4}, (0.1, 0.2, 0.03), cost, 50 * (nit + 1), nit, message,
                          1e12, evaluations=[(0, 0.1, 0.2, 0.03, cost, 0, 1.0)])
    result.checks = {"found": check((0.1, 0.2, 0.03), cost, ours), "paper": check((0.09, 0.26, 0.024), paper_cost,
                                                                                     theirs)}
    return result


def test_ga_section_judges_by_cost_and_says_where_a_lower_cost_settles_slower(tmp_path):
    outcomes = {("hawkmoth", 0.2): (5.85, 5.98, 2.25, 2.23), ("cranefly", 0.2): (3.0, 2.0, 1.0, 2.0)}

    def tuner(species, w0):
        cost, paper_cost, ours, theirs = outcomes.get((species, w0), (1.0, 1.0, 1.0, 1.0))
        return tuning_result(cost, paper_cost, ours, theirs)
    report = Report(tmp_path, kind=FmuKind.NATIVE)
    section_ga_pid(report, sequential_runner, tuner, "a budget")
    title, paragraphs = report.sections[0]
    assert title.startswith("6.")
    assert "at least as good as the paper's in 9 of 10 cases; not in cranefly w0 = 0.2" in paragraphs[0]
    assert "hawkmoth w0 = 0.2 (2.25 s against 2.23 s)" in paragraphs[0]  # lower cost, slower settling
    assert "| hawkmoth | 0.2 |" in paragraphs[1] and "-2.17 %" in paragraphs[1] and "60 (stall)" in paragraphs[1]
    assert report.results["pid_tuning"]["cranefly/0.2"]["paper_gains_cost"] == 2.0


def test_expected_duration_counts_the_plans_runs():
    """With a cost of 1 s a step and nothing per run, the estimate is the plan's step counts: the GA's bound is
    10 cases x popsize x (maxiter + 1) runs of 10 s at the budget's step, shared by the workers."""
    budget = dict(popsize=8, maxiter=4, stall=4, step=5e-4)
    work = planner.planned_work(True, planner.QUICK_PLAN, budget, "pythonfmu", "native")
    costs = {(kind, loop): (1.0, 0.0) for kind in ("pythonfmu", "native") for loop in planner.LOOPS}
    expected = planner.expected_duration(costs, work, workers=2, fixed_s=7.0)
    bound = expected["tuning_bound_s"]
    assert bound == 10 * 8 * 5 * 20000 / 2 and expected["tuning_s"] == planner.TUNING_WORK_SHARE * bound
    assert expected["total_s"] == pytest.approx(7.0 + sum(expected["sections"].values()), rel=1e-12)
    region = [w for w in work if w[0] == "11 stable_region" and w[3] == 5 * 5]  # the 5 x 5 hawkmoth region
    assert len(region) == 1 and region[0][1] == "native" and region[0][4] == 100_000  # 100 s at 1 ms, native
    assert {w[1] for w in work if w[0].startswith(("5", "6", "11"))} == {"native"}  # the study kind
    assert {w[1] for w in work if not w[0].startswith(("5", "6", "11"))} == {"pythonfmu"}  # the report's kind


@pytest.mark.parametrize("quick", [True, False])
def test_the_plan_is_the_same_whatever_the_measured_speed(monkeypatch, quick):
    """``hoverfmu reproduce`` measures the cost of a run for its estimate only: at costs a thousand times apart
    (an idle machine and a very busy one) the report gets the same plan, that of the command and the kind;
    only the estimate differs.  No cluster, no report: the measurement and the report are stand-ins."""
    from contextlib import contextmanager
    from types import SimpleNamespace

    import hoverfmu.cosim.studies.reproduce as package
    from hoverfmu.cosim.studies import cluster
    from hoverfmu.cosim.studies.reproduce import runners
    from hoverfmu.cosim.studies.search import Budget

    @contextmanager
    def shipped(options, files):
        yield SimpleNamespace(scheduler_info=lambda: {"workers": {"a": {}, "b": {}}}), "hash"
    given = []
    monkeypatch.setattr(cluster, "shipped", shipped)
    monkeypatch.setattr(runners, "dask_runner", lambda *args, **kwargs: None)
    monkeypatch.setattr(runners, "dask_tuner", lambda *args, **kwargs: None)
    monkeypatch.setattr(package, "reproduce", lambda *args, **kwargs: given.append(kwargs) or {})
    monkeypatch.setattr(planner, "fixed_seconds", lambda: 40.0)
    options = SimpleNamespace(chosen_kind=FmuKind.PYTHONFMU, fmu_files=lambda kinds: {})  # the default command
    for scale in (1.0, 1e3):
        monkeypatch.setattr(planner, "measure_costs", lambda client, fmu_hash, kinds, scale=scale: {
            (kind, loop): (scale * 2e-6, scale * 1e-3) for kind in kinds for loop in planner.LOOPS})
        cluster.run_reproduce("unused", options, quick, Budget(8, 4, 4))
    idle, busy = given
    assert idle["plan"] == busy["plan"] == planner.report_plan(quick, idle["study_kind"])
    assert idle["levels"] == busy["levels"] == (planner.quick_levels(idle["study_kind"]) if quick else None)
    assert busy["expected"]["total_s"] > 100 * idle["expected"]["total_s"]  # what the speed changes


def test_a_quick_plan_is_fixed_by_the_kind_of_fmu():
    """Native FMUs (FMI 2.0 or 3.0) get the quick resolutions of QUICK_LEVELS, the pythonfmu ones the coarsest."""
    native = planner.report_plan(True, FmuKind.NATIVE)
    assert native == planner.report_plan(True, "native-fmi3") == planner.QUICK_PLAN
    assert (len(native.a_factors), len(native.horizon_species), native.delay_max) == (5, 6, 0.025)
    assert planner.quick_levels("pythonfmu") == {study: 0 for study in planner.QUICK_LADDERS}
    assert planner.report_plan(False, FmuKind.PYTHONFMU) == planner.FULL_PLAN


def test_the_full_budget_is_the_authors_and_only_it_is_called_so():
    from hoverfmu.cosim.studies.search import AUTHORS_BUDGET

    full = planner.FULL_BUDGET
    assert (full["popsize"], full["maxiter"], full["stall"]) == (AUTHORS_BUDGET.popsize, AUTHORS_BUDGET.maxiter,
                                                                 AUTHORS_BUDGET.stall) and full["step"] is None
    assert "(the authors' MATLAB ga defaults)" in planner.budget_text(full)
    assert "authors'" not in planner.budget_text(planner.QUICK_BUDGET)
    assert "authors'" not in planner.budget_text({**full, "stall": full["stall"] + 1})


def test_a_report_of_fmi3_runs_the_native_fmi3_fmus(tmp_path):
    report = Report(tmp_path, kind=FmuKind.NATIVE_FMI3)
    assert report.study_kind is FmuKind.NATIVE_FMI3
    assert report.scenario(t_end=1.0).fmi == 3 and Report(tmp_path, kind=FmuKind.NATIVE).scenario().fmi == 2


def test_a_quick_report_runs_section_11_with_the_native_fmus_and_says_so(tmp_path, monkeypatch):
    from hoverfmu.fmus.compiler import missing_reason

    if missing_reason("linux64") is not None:
        pytest.skip(f"{missing_reason('linux64')}: no native FMUs here, the quick report keeps the pythonfmu kind")
    assert planner.study_kind(FmuKind.PYTHONFMU, quick=True) is FmuKind.NATIVE
    assert planner.study_kind(FmuKind.PYTHONFMU, quick=False) is FmuKind.PYTHONFMU
    assert planner.study_kind(FmuKind.NATIVE_FMI3, quick=True) is FmuKind.NATIVE_FMI3
    seen = []
    record_sections(monkeypatch, seen)
    reproduce(tmp_path, quick=True, kind=FmuKind.PYTHONFMU, study_kind=FmuKind.NATIVE)
    text = (tmp_path / "report.md").read_text()
    assert "those of section 5, the GA's (section 6) and those of sections 11-13 with the native (C) FMUs" in text
    assert json.loads((tmp_path / "results.json").read_text())["study_native"] is True


def test_section_6_reads_the_cost_between_our_gains_and_the_papers(tmp_path):
    """Where our GA's cost is above the paper's gains', the cost along the line between them: a maximum above
    both ends is a barrier (two basins), none is a slope; a best that is a failed run gets no profile."""
    from hoverfmu.cosim.studies.tuning import TuningResult

    def result(cost, paper_cost):
        return TuningResult({}, (1e-4, 1e-4, 1e-5), cost, 1, 1, "", 100.0,
                            checks={"paper": {"cost": paper_cost, "gains": {"kp": 1.0, "ki": 1.0, "kd": 1.0}}})
    results = {("cranefly", 0.2): result(11.0, 7.0), ("bumblebee", 0.2): result(150.0, 90.0),
               ("hawkmoth", 0.2): result(5.8, 6.0)}
    asked = []

    def profile(species, w0, start, end):
        asked.append(species)
        top = 20.0 if species == "cranefly" else 5.0
        return [{"t": t, "cost": c} for t, c in ((-0.25, 12.0), (0.0, 11.0), (0.5, top), (1.0, 7.0), (1.25, 8.0))]
    report = Report(tmp_path)
    paragraphs = basins(report, results, profile)
    assert asked == ["cranefly"]  # the bumblebee's best failed; the hawkmoth's is cheaper than the paper's
    assert "cranefly at w0 = 0.2: the cost rises to 20" in paragraphs[0] and "a barrier" in paragraphs[0]
    assert "bumblebee at w0 = 0.2: the search found no gains whose run completes" in paragraphs[0]
    assert list(report.results["ga_cost_profiles"]) == ["cranefly/0.2"]
    assert (tmp_path / "ga_cost_profiles.png").is_file()
    assert basins(report, {("hawkmoth", 0.2): results[("hawkmoth", 0.2)]}, profile) == []
