"""Where the master finds its FMUs: a build cache keyed by the FMU sources.

``hoverfmu run`` needs no prior ``hoverfmu build``: the first run builds the
three FMUs into ``$HOVERFMU_CACHE`` (default ``~/.cache/hoverfmu``) under a
folder named by a hash of the sources that go into them, so an edit to a
model or to ``fmus/common`` rebuilds, and concurrent processes never see a
half-built folder (each builds aside and renames into place).
"""

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

import pythonfmu

from fmus.build import FMUS_DIR, MODELS, build_all_isolated


def source_hash():
    """Hash of every file packed into the FMUs, plus the pythonfmu version."""
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    for path in sorted([*FMUS_DIR.rglob("*.py"), *FMUS_DIR.rglob("*.c")]):
        digest.update(str(path.relative_to(FMUS_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root():
    return Path(os.environ.get("HOVERFMU_CACHE", Path.home() / ".cache" / "hoverfmu"))


def fmu_paths(directory=None):
    """{model name: .fmu path}; builds into the cache when ``directory`` is None."""
    if directory is not None:
        paths = {name: Path(directory) / f"{name}.fmu" for name in MODELS}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            raise FileNotFoundError(f"FMU not found: {', '.join(missing)}")
        return paths
    folder = cache_root() / f"fmus-{source_hash()}"
    if not all((folder / f"{name}.fmu").is_file() for name in MODELS):
        folder.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix="building-", dir=folder.parent))
        try:
            build_all_isolated(staging)
            try:
                os.replace(staging, folder)
            except OSError:  # another process finished first
                pass
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return {name: folder / f"{name}.fmu" for name in MODELS}
