"""Every script that ships runs: the examples, --help of every subcommand of the README's synopsis, and the
concrete ``hoverfmu`` commands of the ``sh`` blocks of README.md and docs/*.md (the benchmarks' smoke runs:
tests/test_benchmarks.py).

The scripts run as a user runs them (a child process of this interpreter); the doc commands run in-process
(``hoverfmu.cosim.cli.main``, the console script's function) in a temporary folder, with the session's FMUs.
Speed targets stay in the benchmarks: a smoke run proves that a script runs, not how fast.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from hoverfmu.cosim.cli import _make_parser, main

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def run_script(arguments, cwd, timeout=300):
    """The finished child process of ``python arguments...`` in ``cwd`` (this test run's environment: its
    build cache and SOURCE_DATE_EPOCH, tests/conftest.py)."""
    return subprocess.run([sys.executable, *map(str, arguments)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ, MPLBACKEND="Agg"))


def assert_ran(process, *expected):
    assert process.returncode == 0, process.stdout[-2000:] + process.stderr[-4000:]
    assert "Traceback" not in process.stderr, process.stderr[-4000:]
    for text in expected:
        assert text in process.stdout, process.stdout[-4000:]


# --- the examples ------------------------------------------------------------------------------------------

EXAMPLES_RUN = {  # example: (its arguments for a short run, the session fixture given as --fmu-dir, what it writes)
    "controller_swap.py": (["--t-end", "0.5"], "fmu_dir", "out/controller_swap.png"),
    "user_controller.py": (["--t-end", "0.5"], "native_fmu_dir", "out/user_controller/compare.png"),
    "altitude_seeker.py": ([], None, None),  # the model that user_controller.py builds: it imports and defines
}


def test_every_example_is_run():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXAMPLES_RUN), "add the new example to EXAMPLES_RUN"


@pytest.mark.parametrize("example", sorted(EXAMPLES_RUN))
def test_example_runs(example, request, tmp_path):
    arguments, fixture, written = EXAMPLES_RUN[example]
    if fixture is not None:
        arguments = [*arguments, "--fmu-dir", request.getfixturevalue(fixture)]
    assert_ran(run_script([EXAMPLES / example, *arguments], tmp_path))
    if written is not None:
        assert (tmp_path / written).read_bytes()[:4] == b"\x89PNG"


# --- the README's subcommands -------------------------------------------------------------------------------

def sh_blocks(page):
    """The ```sh code blocks of a markdown page, each as its text."""
    return re.findall(r"^```sh\n(.*?)^```", page.read_text(), flags=re.S | re.M)


def readme_subcommands():
    """The subcommands of the README's synopsis (the first sh block under "Command line"), in its order."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Command line"):]
    block = re.search(r"^```sh\n(.*?)^```", section, flags=re.S | re.M).group(1)
    names = []
    for line in block.splitlines():
        if line.startswith("hoverfmu "):  # "hoverfmu species | regenerate-traces ...": each of the alternatives
            names += re.match(r"hoverfmu ([a-z-]+(?: \| [a-z-]+)*)", line).group(1).split(" | ")
    return list(dict.fromkeys(names))


def test_the_readme_synopsis_names_the_subcommands():
    assert {"build", "run", "sweep", "reproduce", "species"} <= set(readme_subcommands())


@pytest.mark.parametrize("subcommand", readme_subcommands())
def test_subcommand_answers_help(subcommand, capsys):
    with pytest.raises(SystemExit) as exited:
        main([subcommand, "--help"])
    assert exited.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: hoverfmu {subcommand}")


# --- the commands shown in README.md and docs/ ---------------------------------------------------------------

def doc_commands(page):
    """The hoverfmu command lines of a page's sh blocks: continuation lines joined, comments dropped."""
    commands = []
    for block in sh_blocks(page):
        for line in block.replace("\\\n", " ").splitlines():
            line = re.sub(r"\s+#.*$", "", line).strip()
            if line.startswith("hoverfmu "):
                commands.append(" ".join(line.split()))
    return commands


def is_synopsis(command):
    """A synopsis, not a command: placeholders (UPPER-CASE words), optional parts [...] or alternatives a|b."""
    return bool(re.search(r"[\[|]|\b[A-Z][A-Z_]+\b", command))


def concrete_commands():
    return [(page, command) for page in PAGES for command in doc_commands(page) if not is_synopsis(command)]


REPRODUCE = "tests/test_reproduce.py (the report's sections on short runs), make reproduce-quick"
NOT_RUN = {  # command: why the tests do not run it, and what runs it instead
    "hoverfmu build --native --out fmus/": "builds every native model (about 10 s here): the session fixtures "
                                           "(tests/conftest.py) build the same set with the command's build function",
    "hoverfmu build --fmi 3 --out fmus/": "builds every native FMI 3.0 model (about 15 s here): the session fixtures",
    "hoverfmu build --out fmus/": "builds the pythonfmu models (about 8 s here): tests/test_cli.py "
                                  "test_build_command_writes_three_fmus",
    "hoverfmu reproduce --native --out out/report": f"the full reproduce (over an hour on 2 cores): {REPRODUCE}",
    "hoverfmu reproduce --quick --native --out out/quick": f"2-3 min on 2 cores: {REPRODUCE}",
    "hoverfmu reproduce --quick --out out/quick": f"about 3 min on 2 cores: {REPRODUCE}",
    "hoverfmu reproduce --quick --fmi 3 --out out/quick-fmi3": f"about 3 min on 2 cores: {REPRODUCE}",
    "hoverfmu sweep sweep.toml --out out/sweep": "the page's sweep.toml is 192 runs of 10 s with noise and delays "
                                                 "(minutes): tests/test_sweep.py",
    "hoverfmu sweep sweep.toml --workers 2 --native --out out/sweep": "the same 192 runs: tests/test_sweep.py",
    "hoverfmu sweep sweep.toml --scheduler tcp://head:8786 --out out/sweep": "a cluster of the reader's (host "
                                                                             "head): tests/test_cluster.py",
    "hoverfmu convert-store out/sweep": "the store of the sweeps above: tests/test_store.py "
                                        "test_convert_store_moves_run_files_into_the_table",
    "hoverfmu tune-pid --species hawkmoth --w0 0.2 --native --out out/tune": "CMA-ES, up to 4000 runs: "
                                                                             "tests/test_tuning.py, "
                                                                             "benchmarks/ten_tunings.sh",
    "hoverfmu tune-pid --species hawkmoth --w0 0.2 --algorithm ga --native --out out/tune-ga":
        "the authors' budget (up to 15050 runs): tests/test_tuning.py, benchmarks/ten_tunings.sh --algorithm ga",
    "hoverfmu tune-pid --species hawkmoth --algorithm ga --popsize 20 --maxiter 40 --stall 10 --native "
    "--out out/tune-small":
        "up to 820 runs of 10 s (a minute or more on 2 cores): tests/test_tuning.py, at smaller budgets",
    "hoverfmu tune-pid --species hawkmoth --fmi 3 --out out/tune-fmi3": "the authors' budget: tests/test_cluster.py "
                                                                        "tunes with the FMI 3.0 FMUs",
}
STUDY = """[base]
t_end = 0.2
native = true
[grid]
species = ["hawkmoth", "hoverfly"]
w0 = [0.2, -0.2]
[grid.params]
"controller.K" = [5000, 10000]
"""
"""study.toml, which docs/sweeps.md leaves to the reader: a small one with the options its plots name."""


def test_the_commands_listed_as_not_run_are_in_the_docs():
    """Every other concrete command is run below, page by page, so a new one is run without a change here."""
    commands = {command for _, command in concrete_commands()}
    assert set(NOT_RUN) <= commands, f"no longer in the docs: {set(NOT_RUN) - commands}"
    assert {p.name for p in pages_with_short_commands()} >= {"master.md", "sweeps.md"}  # the extraction finds them


def test_the_commands_not_run_are_accepted_by_the_cli():
    """What the tests do not run still parses: every option of those doc commands exists."""
    for command in NOT_RUN:
        _make_parser().parse_args(shlex.split(command)[1:])


def inputs_for(command, folder):
    """Write the files a doc command reads and the page leaves to the reader (a controller FMU, a sweep file)."""
    if "Seeker.fmu" in command and not (folder / "Seeker.fmu").exists():
        sys.path.insert(0, str(Path(__file__).parent))
        import third_party

        why = third_party.missing_compiler()
        if why:
            pytest.skip(f"Seeker.fmu cannot be built: {why}")
        third_party.build_c_fmu("Seeker", folder)
    if "study.toml" in command:
        (folder / "study.toml").write_text(STUDY)


def with_session_fmus(arguments, request):
    """``arguments`` with --fmu-dir of the session's FMUs of their kind, where the subcommand takes it."""
    if "--fmu-dir" in arguments or not any(a.dest == "fmu_dir" for a in subparser(arguments[0])._actions):
        return arguments
    fixture = ("native3_fmu_dir" if "--fmi" in arguments and arguments[arguments.index("--fmi") + 1] == "3"
               else "native_fmu_dir" if "--native" in arguments else "fmu_dir")
    return [*arguments, "--fmu-dir", str(request.getfixturevalue(fixture))]


def subparser(name):
    top = _make_parser()
    (commands,) = (a for a in top._actions if a.dest == "command")
    return commands.choices[name]


def pages_with_short_commands():
    return sorted({page for page, command in concrete_commands() if command not in NOT_RUN},
                  key=lambda p: p.name)


@pytest.mark.parametrize("page", pages_with_short_commands(), ids=lambda p: str(p.relative_to(REPO)))
def test_the_short_commands_of_a_page_run_as_shown(page, request, tmp_path, monkeypatch, capsys):
    """A page's commands in its order, in one folder (a plot reads the sweep before it)."""
    monkeypatch.chdir(tmp_path)
    for shown in (c for p, c in concrete_commands() if p == page and c not in NOT_RUN):
        inputs_for(shown, tmp_path)
        arguments = with_session_fmus(shlex.split(shown)[1:], request)
        code = main(arguments)
        assert code == 0, f"{shown}: exit {code}: {capsys.readouterr().err[-2000:]}"
