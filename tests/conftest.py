"""Shared fixtures: the FMUs are built once per session, in a child process.

``make test`` runs the suite on two pytest-xdist workers (``-n 2 --dist loadfile``: a test file stays on one
worker, so its module fixtures are made once).  What the workers can share they share: each FMU set is built
once into a folder of the whole run, under a lock (:func:`built_once`), and the build cache too.
"""

import fcntl
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SEED = REPO.parent / "shared" / "seed"


SOURCE_DATE_EPOCH = "1767225600"
"""2026-01-01T00:00:00Z: the generation date of the session's FMUs, so that every build of the same sources is
byte-identical (the reproducible-builds convention; fmus/description.py)."""


def run_root(tmp_path_factory):
    """A folder of this test run that every xdist worker sees (the session's own without xdist)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def built_once(tmp_path_factory, name, build):
    """``run_root/name``, filled by ``build(folder)`` in the first worker that asks (the others wait on the
    lock and take it as it is)."""
    root = run_root(tmp_path_factory)
    out = root / name
    with open(root / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not (out / ".built").is_file():
            shutil.rmtree(out, ignore_errors=True)
            out.mkdir(parents=True)
            build(out)
            (out / ".built").touch()
    return out


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep the FMU build cache of the test run away from the user's (one for all workers: its folders are
    written atomically), and its builds reproducible."""
    cache = run_root(tmp_path_factory) / "cache"
    cache.mkdir(exist_ok=True)
    os.environ["HOVERFMU_CACHE"] = str(cache)
    # the temporary folders of this process and its children (the FMUs' unpacked copies) inside the run's: a
    # process the tests kill leaves its copies there, for pytest to clean, not in the system's /tmp
    scratch = run_root(tmp_path_factory) / "scratch"
    scratch.mkdir(exist_ok=True)
    os.environ["TMPDIR"] = str(scratch)
    tempfile.tempdir = None  # tempfile reads TMPDIR again
    os.environ["SOURCE_DATE_EPOCH"] = SOURCE_DATE_EPOCH


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    from hoverfmu.fmus.build import build_all_isolated

    return built_once(tmp_path_factory, "fmus", build_all_isolated)


@pytest.fixture(scope="session")
def native_fmu_dir(tmp_path_factory):
    """All five models as native FMUs (linux64, win64 with mingw-w64, sources), built once."""
    from hoverfmu.fmus.build import build_all_isolated
    from hoverfmu.fmus.compiler import missing_reason
    from hoverfmu.fmus.models import ALL_MODELS

    reason = missing_reason("linux64")
    if reason is not None:
        pytest.skip(f"{reason}: the native FMUs have no binary to load here")
    return built_once(tmp_path_factory, "native_fmus", lambda out: build_all_isolated(out, tuple(ALL_MODELS), "native"))


@pytest.fixture(scope="session")
def fmu_dirs(fmu_dir, block_fmu_dir, native_fmu_dir):
    """{kind: {model: .fmu path}} of every FMI 2.0 FMU of both kinds (the FMI 2.0 conformance suite and the
    FMI 2.0 master run each of them; every_fmu_dirs adds FMI 3.0's)."""
    pythonfmu = {p.stem: p for p in [*fmu_dir.glob("*.fmu"), *block_fmu_dir.glob("*.fmu")]}
    return {"pythonfmu": pythonfmu, "native": {p.stem: p for p in native_fmu_dir.glob("*.fmu")}}


@pytest.fixture(scope="session")
def native3_fmu_dir(tmp_path_factory):
    """All five models as native FMI 3.0 FMUs (x86_64-linux, x86_64-windows with mingw-w64, aarch64-linux with
    gcc-aarch64-linux-gnu, sources), built once."""
    from hoverfmu.fmus.build import build_all_isolated
    from hoverfmu.fmus.compiler import missing_reason
    from hoverfmu.fmus.models import ALL_MODELS

    reason = missing_reason("x86_64-linux")
    if reason is not None:
        pytest.skip(f"{reason}: the native FMI 3.0 FMUs have no binary to load here")
    return built_once(tmp_path_factory, "native3_fmus",
                      lambda out: build_all_isolated(out, tuple(ALL_MODELS), "native-fmi3"))


@pytest.fixture(scope="session")
def every_fmu_dirs(fmu_dirs, native3_fmu_dir):
    """{kind: {model: .fmu path}} of every FMU of every kind and FMI version: fmu_dirs and "native-fmi3"."""
    return {**fmu_dirs, "native-fmi3": {p.stem: p for p in native3_fmu_dir.glob("*.fmu")}}


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """(wine loader, environment with a fresh WINEPREFIX of this session), shared by the FMI 2.0 and FMI 3.0
    hosts: a persistent wineserver (-p) serves them all, so the prefix is made once (wineboot, about 10 s
    here) and each host then starts in about 0.2 s; the server is stopped after the session.  Skips with
    the toolchain's note when mingw-w64 cannot build or wine64 cannot run a win64 program."""
    from hoverfmu.fmus.compiler import missing_reason
    from hoverfmu.fmus.toolchain import WINE_QUIET, find_wine, find_wineserver, wine_problem

    if missing_reason("win64") is not None:
        pytest.skip(f"{missing_reason('win64')}: no win64 DLLs or host to run")
    loader = find_wine()
    if loader is None:
        pytest.skip(wine_problem())
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = {"PATH": "/usr/bin:/bin", "LANG": "C.UTF-8", "HOME": str(prefix), "WINEPREFIX": str(prefix), **WINE_QUIET}
    server = find_wineserver(loader)
    quiet = dict(env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if server is not None:
        # it detaches and stays until -k, and so do the services that making the prefix starts (wineboot):
        # neither may hold a test's pipes, or its run() would wait for them
        subprocess.run([server, "-p"], timeout=60, **quiet)
        subprocess.run([loader, "wineboot", "-i"], timeout=300, **quiet)
    try:
        problem = wine_problem(env)
        if problem is not None:
            pytest.skip(problem)
        yield loader, env
    finally:
        if server is not None:
            subprocess.run([server, "-k"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           timeout=60)  # this prefix's server only


@pytest.fixture(scope="session")
def cmake():
    """Skips with the toolchain's note unless cmake builds a C library (what `fmpy compile` runs)."""
    from hoverfmu.fmus.toolchain import cmake_problem

    if cmake_problem() is not None:
        pytest.skip(cmake_problem())


@pytest.fixture(scope="session")
def paper_source():
    files = sorted(SEED.glob("*.txt")) if SEED.is_dir() else []
    if not files:
        pytest.skip(f"paper source not found in {SEED}")
    return files[0].read_text()


@pytest.fixture(scope="session")
def block_fmu_dir(tmp_path_factory):
    """The function-block FMUs (TransportDelay, GaussianNoise), built once, in a child process."""
    from hoverfmu.fmus.build import build_all_isolated
    from hoverfmu.fmus.models import BLOCKS

    return built_once(tmp_path_factory, "block_fmus", lambda out: build_all_isolated(out, tuple(BLOCKS)))


@pytest.fixture(scope="session")
def client():
    """A 2-worker Dask LocalCluster shared by the sweep and tuning tests."""
    from hoverfmu.cosim.studies.dask_runner import open_client

    with open_client(workers=2) as dask_client:
        yield dask_client


@pytest.fixture(scope="session")
def fmu_hash(client, fmu_dir):
    """The session's FMUs, shipped to the shared cluster."""
    from hoverfmu.cosim.studies.dask_runner import read_fmus, ship_fmus

    return ship_fmus(client, read_fmus(fmu_dir))


@pytest.fixture(scope="session")
def installed(tmp_path_factory):
    """(hoverfmu console script, python, its site-packages) of a fresh venv with the wheel installed
    (not editable); its other dependencies come from this environment through a .pth line (installing
    numpy, scipy, dask... again would need the network and a minute)."""
    try:
        import setuptools
    except ImportError:
        pytest.skip("setuptools is not installed: the wheel cannot be built without network access")
    if int(setuptools.__version__.split(".")[0]) < 77:
        pytest.skip(f"setuptools {setuptools.__version__} < 77 cannot build this pyproject.toml")
    venv = built_once(tmp_path_factory, "install", _install_the_wheel) / "venv"
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                          capture_output=True, text=True, check=True).stdout.strip()
    return venv / "bin" / "hoverfmu", python, Path(site)


def _install_the_wheel(root):
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet",
                            "-w", str(root / "wheel"), str(REPO)], capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stderr
    (wheel,) = (root / "wheel").glob("hoverfmu-*.whl")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                          capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "hoverfmu-test-dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    installed = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
                                "--no-deps", "--no-index", str(wheel)], capture_output=True, text=True, timeout=300)
    assert installed.returncode == 0, installed.stderr
