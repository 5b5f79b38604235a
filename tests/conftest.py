"""Shared fixtures: the FMUs are built once per session, in a child process."""

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SEED = REPO.parent / "shared" / "seed"


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Keep the FMU build cache of the test session away from the user's."""
    os.environ["HOVERFMU_CACHE"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    from fmus.build import build_all_isolated

    out = tmp_path_factory.mktemp("fmus")
    build_all_isolated(out)
    return out


@pytest.fixture(scope="session")
def paper_source():
    files = sorted(SEED.glob("*.txt")) if SEED.is_dir() else []
    if not files:
        pytest.skip(f"paper source not found in {SEED}")
    return files[0].read_text()


@pytest.fixture(scope="session")
def block_fmu_dir(tmp_path_factory):
    """The function-block FMUs (TransportDelay, GaussianNoise), built once, in a child process."""
    from fmus.build import BLOCKS, build_all_isolated

    out = tmp_path_factory.mktemp("block_fmus")
    build_all_isolated(out, tuple(BLOCKS))
    return out


@pytest.fixture(scope="session")
def client():
    """A 2-worker Dask LocalCluster shared by the sweep and tuning tests."""
    from cosim.dask_runner import open_client

    with open_client(workers=2) as dask_client:
        yield dask_client


@pytest.fixture(scope="session")
def fmu_hash(client, fmu_dir):
    """The session's FMUs, shipped to the shared cluster."""
    from cosim.dask_runner import read_fmus, ship_fmus

    return ship_fmus(client, read_fmus(fmu_dir))
