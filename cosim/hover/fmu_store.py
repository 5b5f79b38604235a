"""Where the master finds its FMUs: a build cache keyed by the FMU sources.

``hoverfmu run`` needs no prior ``hoverfmu build``: the first run builds the
FMUs it needs into ``$HOVERFMU_CACHE`` (default ``~/.cache/hoverfmu``) under a
folder named by the kind and a hash of everything that goes into them, so an
edit to a model, to ``fmus/common`` or ``fmus/c`` rebuilds, and concurrent
processes never see a half-built FMU (each builds aside and renames every
file into place).
"""

import hashlib
import importlib.metadata
import os
import shutil
import sys
import tempfile
from pathlib import Path

from hoverfmu.fmus.compiler import PLATFORMS, cache_root, find_compiler
from hoverfmu.fmus.models import FMUS_DIR, MODELS

PACKED = ("*.py", "*.c", "*.h", "*.md", "*.csv")
"""Every kind of file the build puts into an FMU."""


def kind_name(native):
    return "native" if native else "pythonfmu"


def source_hash(native=False):
    """Hash of every file packed into the FMUs, the kind, the tools that build them and this interpreter.

    The interpreter counts because the pythonfmu kind records its libpython
    and home for native hosts; the compilers, because they decide which
    binaries an FMU carries.
    """
    digest = hashlib.sha256(f"{kind_name(native)}|{importlib.metadata.version('pythonfmu')}".encode())
    digest.update(f"{sys.version}|{sys.base_prefix}".encode())
    digest.update("|".join(str(find_compiler(p)) for p in PLATFORMS).encode())
    for path in sorted(p for pattern in PACKED for p in FMUS_DIR.rglob(pattern)):
        digest.update(str(path.relative_to(FMUS_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def fmu_paths(directory=None, names=tuple(MODELS), native=False):
    """{model name: .fmu path} of ``names`` (default: the three models).

    From ``directory`` when given (FileNotFoundError if one is missing), else
    from the cache, building the missing ones of the kind ``native`` asks for.
    """
    if directory is not None:
        paths = {name: Path(directory) / f"{name}.fmu" for name in names}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            raise FileNotFoundError(f"FMU not found: {', '.join(missing)}")
        return paths
    folder = cache_root() / f"fmus-{kind_name(native)}-{source_hash(native)}"
    missing = [name for name in names if not (folder / f"{name}.fmu").is_file()]
    if missing:
        from hoverfmu.fmus.build import build_all_isolated  # only when building: its imports cost a run

        folder.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix="building-", dir=folder.parent))
        try:
            build_all_isolated(staging, missing, kind_name(native))
            for name in missing:  # one atomic rename per file: a reader never sees half an FMU
                os.replace(staging / f"{name}.fmu", folder / f"{name}.fmu")
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return {name: folder / f"{name}.fmu" for name in names}
