"""Where the master finds its FMUs: a build cache keyed by the FMU sources.

``hoverfmu run`` needs no prior ``hoverfmu build``: the first run builds the
FMUs it needs into ``$HOVERFMU_CACHE`` (default ``~/.cache/hoverfmu``) under a
folder named by the kind, the FMI version and a hash of everything that goes
into them, so an edit to a model, to ``fmus/common`` or ``fmus/c`` rebuilds,
and concurrent processes never see a half-built FMU (each builds aside and
renames every file into place).
"""

import hashlib
import importlib.metadata
import os
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

from hoverfmu.cosim.hover.scenario import ScenarioError
from hoverfmu.fmus.compiler import CompileError, cache_root, find_compiler, kind_platforms, missing_reason
from hoverfmu.fmus.errors import FmuNotFoundError
from hoverfmu.fmus.kinds import FmuKind
from hoverfmu.fmus.models import ALL_MODELS, FMUS_DIR, MODELS, model_class

PACKED = ("*.py", "*.c", "*.h", "*.md", "*.csv")
"""Every kind of file the build puts into an FMU."""


def source_hash(kind=FmuKind.PYTHONFMU):
    """Hash of every file packed into the FMUs, the kind, the FMI version, the tools that build them and this
    interpreter.

    The interpreter counts because the pythonfmu kind records its libpython
    and home for native hosts; the compilers, because they decide which
    binaries an FMU carries.
    """
    key = kind.value.replace("-", "|")  # "native-fmi3" hashed as "native|fmi3", as before kinds had names
    digest = hashlib.sha256(f"{key}|{importlib.metadata.version('pythonfmu')}".encode())
    digest.update(f"{sys.version}|{sys.base_prefix}".encode())
    native = FmuKind.of(True, kind.fmi)  # the C compilers of the FMI version, for either kind as before
    digest.update("|".join(str(find_compiler(p)) for p in kind_platforms(native)).encode())
    for path in sorted(p for pattern in PACKED for p in FMUS_DIR.rglob(pattern)):
        digest.update(str(path.relative_to(FMUS_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def fmi_version_of(path):
    """2 or 3: the fmiVersion of an .fmu file (read from its model description only)."""
    try:
        with zipfile.ZipFile(path) as fmu:
            head = fmu.read("modelDescription.xml")[:4096].decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile) as error:
        raise ScenarioError(f"{path} is not an FMU: {error}") from None
    found = re.search(r'fmiVersion\s*=\s*"([^"]*)"', head)
    version = found.group(1) if found else "unknown"
    return 3 if version.startswith("3.") else 2 if version == "2.0" else version


LEFT_OUT = ".left-out-platforms"
"""A cache folder's list of the platforms its FMUs lack because their compiler did not work when they were
built: the one case in which a cached set is checked against the tools again."""


def _note_left_out_platforms(folder, fmus, kind):
    """Write :data:`LEFT_OUT` for the platforms some of ``fmus`` have no binaries for."""
    lacking = set()
    for path in fmus:
        with zipfile.ZipFile(path) as fmu:
            present = {name.split("/")[1] for name in fmu.namelist() if name.startswith("binaries/")}
        lacking |= set(kind_platforms(kind)) - present
    if lacking:
        (folder / LEFT_OUT).write_text("\n".join(sorted(lacking)) + "\n")


def _forget_if_tools_were_mended(folder):
    """Drop a cached set built without some platform once that platform's compiler works (probed only then)."""
    marker = folder / LEFT_OUT
    if not marker.is_file():
        return
    if all(missing_reason(platform) is None for platform in marker.read_text().split()):
        for fmu in folder.glob("*.fmu"):
            fmu.unlink(missing_ok=True)
        marker.unlink(missing_ok=True)


def fmu_paths(directory=None, names=tuple(MODELS), kind=FmuKind.PYTHONFMU):
    """{model name: .fmu path} of ``names`` (default: the three models) of ``kind`` (an FmuKind).

    From ``directory`` when given (FmuNotFoundError if one is missing; a ScenarioError if one is not
    of the kind's FMI version), else from the cache, building the missing ones.
    """
    kind = FmuKind.named(kind)
    fmi = kind.fmi
    if directory is not None:
        paths = {name: Path(directory) / f"{name}.fmu" for name in names}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            raise FmuNotFoundError(f"FMU not found: {', '.join(missing)}")
        for path in paths.values():
            version = fmi_version_of(path)
            if version != fmi:
                raise ScenarioError(f"{path} is an FMI {version}{'.0' if version in (2, 3) else ''} FMU; "
                                    f"FMI {fmi}.0 FMUs are asked for (--fmi {fmi})")
        return paths
    folder = cache_root() / f"fmus-{kind.value}-{source_hash(kind)}"
    _forget_if_tools_were_mended(folder)
    missing = [name for name in names if not (folder / f"{name}.fmu").is_file()]
    if missing:
        from hoverfmu.fmus.build import build_all_isolated  # only when building: its imports cost a run

        folder.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix="building-", dir=folder.parent))
        try:
            build_all_isolated(staging, missing, kind)
            _note_left_out_platforms(folder, [staging / f"{name}.fmu" for name in missing], kind)
            for name in missing:  # one atomic rename per file: a reader never sees half an FMU
                os.replace(staging / f"{name}.fmu", folder / f"{name}.fmu")
        except CompileError as error:  # e.g. no compiler works for the native kind: one line, no traceback
            raise ScenarioError(f"cannot build the FMUs: {str(error).splitlines()[0]}") from None
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return {name: folder / f"{name}.fmu" for name in names}


def variable_orders(slave):
    """{variable: the highest time derivative it gives or follows} of a slave of one of hoverfmu's FMUs, from the
    variable table it was built from (``Var.derivatives``: output by output what its maxOutputDerivativeOrder and
    canInterpolateInputs say for the whole FMU), else None: the master's StepControl.variable_orders."""
    name = slave.description.modelName
    if not slave.from_hoverfmu or name not in ALL_MODELS:
        return None
    return {var.name: var.derivatives for var in model_class(name).VARIABLES}
