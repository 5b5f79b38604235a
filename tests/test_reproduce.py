"""Pieces of `hoverfmu reproduce` (the whole report runs in `make reproduce-quick`, about 2 min)."""

import json

import pytest

from hoverfmu.cosim.studies import reproduce
from hoverfmu.cosim.studies.reproduce import Report, amplitude_step, difference, section_wdot2, sequential_runner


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


def test_report_md_html_and_results_json_are_written(tmp_path, monkeypatch):
    # only the species table: the other sections are exercised above and in `make reproduce-quick`
    for name in ("section_trajectories", "section_open_loop", "section_delay_noise", "section_smoothing",
                 "section_es_vs_pid", "section_eigenvalues", "section_wdot2"):
        monkeypatch.setattr(reproduce, name, lambda report, *args: None)
    results = reproduce.reproduce(tmp_path, quick=True)
    stored = json.loads((tmp_path / "results.json").read_text())
    assert stored["quick"] is True and stored["elapsed_s"] == pytest.approx(results["elapsed_s"])
    assert (tmp_path / "report.html").read_text().startswith("<!DOCTYPE html>")
    assert "## 1. Species parameters" in (tmp_path / "report.md").read_text()
