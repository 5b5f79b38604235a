"""Where the master finds its FMUs: a build cache keyed by the FMU sources.

``hoverfmu run`` needs no prior ``hoverfmu build``: the first run builds the
three FMUs into ``$HOVERFMU_CACHE`` (default ``~/.cache/hoverfmu``) under a
folder named by a hash of the sources that go into them, so an edit to a
model or to ``fmus/common`` rebuilds, and concurrent processes never see a
half-built FMU (each builds aside and renames every file into place).
"""

import hashlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pythonfmu

from fmus.build import FMUS_DIR, MODELS, build_all_isolated


def source_hash():
    """Hash of every file packed into the FMUs, the pythonfmu version and this interpreter.

    The interpreter counts because the build records its libpython and home
    in the FMUs for native hosts (``fmus.shim.python_config``).
    """
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    digest.update(f"{sys.version}|{sys.base_prefix}".encode())
    packed = ("*.py", "*.c", "*.md", "*.csv")  # everything the build puts into an FMU
    for path in sorted(p for pattern in packed for p in FMUS_DIR.rglob(pattern)):
        digest.update(str(path.relative_to(FMUS_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root():
    return Path(os.environ.get("HOVERFMU_CACHE", Path.home() / ".cache" / "hoverfmu"))


def fmu_paths(directory=None, names=tuple(MODELS)):
    """{model name: .fmu path} of ``names`` (default: the three models).

    Builds the missing ones into the cache when ``directory`` is None; the
    block FMUs (``fmus.build.BLOCKS``) are built there on first request.
    """
    if directory is not None:
        paths = {name: Path(directory) / f"{name}.fmu" for name in names}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            raise FileNotFoundError(f"FMU not found: {', '.join(missing)}")
        return paths
    folder = cache_root() / f"fmus-{source_hash()}"
    missing = [name for name in names if not (folder / f"{name}.fmu").is_file()]
    if missing:
        folder.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix="building-", dir=folder.parent))
        try:
            build_all_isolated(staging, missing)
            for name in missing:  # one atomic rename per file: a reader never sees half an FMU
                os.replace(staging / f"{name}.fmu", folder / f"{name}.fmu")
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return {name: folder / f"{name}.fmu" for name in names}
