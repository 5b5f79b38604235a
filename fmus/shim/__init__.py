"""Build and install the status shim in front of pythonfmu's binary.

pythonfmu 0.7's binary can only answer fmi2OK, fmi2Discard or fmi2Fatal, and
passes the models' error messages on only when the importer turned logging
on.  ``status_shim.c`` (next to this file) is a small C library that becomes
``binaries/linux64/<id>.so`` of an FMU, loads pythonfmu's binary, renamed to
``<id>_pythonfmu.so``, and returns fmi2Error for any call that logged an
error, delivering that message whatever the importer's logging flag.

A C compiler is optional: without one :func:`compile_shim` returns None and
the FMU keeps pythonfmu's own binary (errors are then seen as logged
messages and fmi2Discard only).
"""

import logging
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

SOURCE = Path(__file__).resolve().parent / "status_shim.c"
LINUX_BINARIES = "binaries/linux64/"
REAL_SUFFIX = "_pythonfmu.so"  # must match real_suffix in status_shim.c

_log = logging.getLogger(__name__)


def find_c_compiler():
    """The C compiler to use ($CC first, then cc, gcc, clang), or None.

    Looked up on every call (nothing cached), so a changed $CC or PATH is seen.
    """
    candidates = [os.environ["CC"]] if os.environ.get("CC") else []
    for name in candidates + ["cc", "gcc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def fmi_headers():
    """fmpy's copy of the FMI 2.0 headers, or None: the shim compiles against them."""
    try:
        import fmpy
    except ImportError:
        return None
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    return folder if (folder / "fmi2Functions.h").is_file() else None


def compile_command(compiler, headers, target):
    """The compiler command line (the flags the shim is kept warning-free with)."""
    return [compiler, "-std=c99", "-Wall", "-Wextra", "-O2", "-shared", "-fPIC",
            f"-I{headers}", "-o", str(target), str(SOURCE), "-ldl"]


def compile_shim(out_dir):
    """Compile the shim to ``out_dir/status_shim.so``; return its path or None.

    Never raises: a build without a compiler (or with a failing one) must
    still produce working FMUs, just without the shim.  The reason is logged.
    """
    compiler, headers = find_c_compiler(), fmi_headers()
    if compiler is None or headers is None:
        _log.warning("status shim not built: %s", "no C compiler" if compiler is None
                     else "fmpy's FMI headers not found")
        return None
    try:
        target = Path(out_dir) / "status_shim.so"
        target.parent.mkdir(parents=True, exist_ok=True)
        result = subprocess.run(compile_command(compiler, headers, target),
                                capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.SubprocessError) as error:
        _log.warning("status shim not built: %s", error)
        return None
    if result.returncode != 0 or not target.is_file():
        _log.warning("status shim not built (%s exited with %s):\n%s", compiler,
                     result.returncode, result.stderr)
        return None
    return target


def model_identifier(archive):
    """The co-simulation modelIdentifier of an open FMU archive (names its binaries)."""
    root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    cosim = root.find("CoSimulation")
    if cosim is None or not cosim.get("modelIdentifier"):
        raise ValueError(f"{archive.filename}: no CoSimulation modelIdentifier")
    return cosim.get("modelIdentifier")


def _entries(archive, shim):
    """(ZipInfo, data) of the new archive: linux64 binary renamed, shim in its place.

    Installing twice keeps the first ``_pythonfmu.so`` (the real binary) and
    only refreshes the shim, so a re-run cannot lose pythonfmu's binary.
    """
    binary = LINUX_BINARIES + model_identifier(archive) + ".so"
    real = binary[:-len(".so")] + REAL_SUFFIX
    names = set(archive.namelist())
    for item in archive.infolist():
        data = archive.read(item.filename)
        if item.filename == binary:
            if real not in names:
                yield _copy(item, real), data
            data = shim
        yield _copy(item, item.filename), data


def _copy(item, name):
    """A fresh ZipInfo like ``item`` (date, permissions, compression) named ``name``.

    Fresh because writestr updates the ZipInfo it gets, and the source
    archive's own objects must stay valid for reading.
    """
    info = zipfile.ZipInfo(name, date_time=item.date_time)
    info.external_attr, info.compress_type = item.external_attr, item.compress_type
    return info


def install_shim(fmu_path, shim_so):
    """Put the shim in front of pythonfmu's linux64 binary inside the FMU.

    ``binaries/linux64/<id>.so`` becomes ``<id>_pythonfmu.so`` and the shim
    takes its name; other entries (win64, resources) are copied unchanged.
    The archive is rewritten to a temporary file in the same folder and
    swapped in with os.replace, so a failure never leaves a broken FMU.
    """
    fmu_path, shim = Path(fmu_path), Path(shim_so).read_bytes()
    handle, tmp = tempfile.mkstemp(prefix=fmu_path.name + ".", suffix=".tmp", dir=fmu_path.parent)
    os.close(handle)
    try:
        with zipfile.ZipFile(fmu_path) as source, \
                zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as target:
            for item, data in _entries(source, shim):
                target.writestr(item, data)
        os.replace(tmp, fmu_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
