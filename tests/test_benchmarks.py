"""Every benchmark that ships runs: each script's --smoke mode (a few runs, figures printed, exit 0), and the
shell scripts' --help and dry run.  A smoke run proves that a script runs, not how fast: speed targets stay in
the benchmarks themselves.  (A file of their own, so that the suite's two workers can run them beside
tests/test_scripts.py.)
"""

import shlex
import subprocess

import pytest
from test_scripts import REPO, assert_ran, run_script

from hoverfmu.cosim.cli import _make_parser

BENCHMARKS = REPO / "benchmarks"


def pythonfmu_with_blocks(fmu_dir, block_fmu_dir, folder):
    """One folder holding the session's pythonfmu models and function blocks (links, nothing built)."""
    folder.mkdir()
    for fmu in [*fmu_dir.glob("*.fmu"), *block_fmu_dir.glob("*.fmu")]:
        (folder / fmu.name).symlink_to(fmu)
    return folder


SMOKES = {  # script: (the session fixtures it takes as --fmu-dir KIND=fixture, what its output shows)
    "bench_cosim.py": ({"native": "native_fmu_dir", "native-fmi3": "native3_fmu_dir", "pythonfmu": "fmu_dir"},
                       ("targets", "EXCHANGE", "our native master's z bit for bit: True")),
    "bench_fmi3_front.py": ({"native": "native_fmu_dir", "native-fmi3": "native3_fmu_dir"}, ("ratio",)),
    "bench_sweep.py": ({"native": "native_fmu_dir", "pythonfmu": "fmu_dir"}, ("parallel efficiency",)),
    "bench_tuning.py": ({"native": "native_fmu_dir", "pythonfmu": "fmu_dir"}, ("after / before",)),
    "compare_tuners.py": ({"native": "native_fmu_dir"}, ("cost / the paper's gains' cost",)),
    "accuracy.py": ({}, ("max|z_cosim - z_ref|", "hawkmoth hand PID")),
    "bench_tolerance.py": ({"native": "native_fmu_dir"}, ("targets", "two coupled Oscillators")),
}
LIBRARIES = ("common.py",)
"""Modules of the benchmarks that are not scripts."""


def benchmark_scripts():
    return sorted(p.name for p in BENCHMARKS.glob("*.py") if p.name not in LIBRARIES)


def test_every_benchmark_script_has_a_smoke_run():
    assert benchmark_scripts() == sorted(SMOKES), "add the new benchmark's --smoke to SMOKES"


@pytest.mark.parametrize("script", sorted(SMOKES))
def test_benchmark_smoke_run(script, request, tmp_path):
    fixtures, expected = SMOKES[script]
    arguments = [BENCHMARKS / script, "--smoke"]
    for kind, fixture in fixtures.items():
        arguments += ["--fmu-dir", f"{kind}={request.getfixturevalue(fixture)}"]
    if script == "accuracy.py":  # its delay case takes the TransportDelay block from the same folder
        folder = pythonfmu_with_blocks(request.getfixturevalue("fmu_dir"), request.getfixturevalue("block_fmu_dir"),
                                       tmp_path / "fmus")
        arguments += ["--fmu-dir", folder]
    if script == "compare_tuners.py":
        arguments += ["--out", tmp_path / "out"]
    process = run_script(arguments, tmp_path)
    assert_ran(process, *expected)
    assert "the C loops are skipped" not in process.stdout  # native_loops.c compiled (the fixtures have a compiler)


def test_every_c_file_of_the_benchmarks_is_compiled_by_a_smoke_run():
    """native_loops.c (bench_cosim.py) and front_versions.c (bench_fmi3_front.py) build in those smoke runs."""
    sources = {p.name: p.read_text() for p in BENCHMARKS.glob("*.py") if p.name in SMOKES}
    for c_file in BENCHMARKS.glob("*.c"):
        assert any(c_file.name in text for text in sources.values()), f"no benchmark compiles {c_file.name}"


def shell_scripts():
    return sorted(BENCHMARKS.glob("*.sh"))


@pytest.mark.parametrize("script", shell_scripts(), ids=lambda p: p.name)
def test_shell_script_parses_and_answers_help(script):
    assert subprocess.run(["bash", "-n", str(script)], capture_output=True).returncode == 0
    helped = subprocess.run(["bash", str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert helped.returncode == 0 and "Usage:" in helped.stdout, helped.stderr


def test_ten_tunings_dry_run_prints_ten_commands_the_cli_accepts(tmp_path):
    printed = subprocess.run(["bash", str(BENCHMARKS / "ten_tunings.sh"), "--dry-run", str(tmp_path / "out")],
                             capture_output=True, text=True, timeout=60)
    assert printed.returncode == 0, printed.stderr
    commands = [shlex.split(line) for line in printed.stdout.splitlines()]
    assert len(commands) == 10 and not (tmp_path / "out").exists()  # nothing started, nothing written
    for command in commands:
        assert command[0].endswith("hoverfmu")
        args = _make_parser().parse_args([a.replace("ADDRESS", "tcp://127.0.0.1:8786") for a in command[1:]])
        assert args.command == "tune-pid" and args.native
