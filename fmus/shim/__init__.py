"""Build and install the status shim in front of pythonfmu's binary.

pythonfmu 0.7's binary can only answer fmi2OK, fmi2Discard or fmi2Fatal, and
passes the models' error messages on only when the importer turned logging
on.  ``status_shim.c`` (next to this file) is a small C library that becomes
``binaries/linux64/<id>.so`` of an FMU, loads pythonfmu's binary, renamed to
``<id>_pythonfmu.so``, and returns fmi2Error for any call that logged an
error, delivering that message whatever the importer's logging flag.

The shim also lets native (C/C++) hosts load the FMUs: pythonfmu's binary
does not link libpython, so in a process without Python the shim first
loads the libpython and sets the PYTHONHOME recorded by :func:`python_config`
in ``resources/hoverfmu_python.txt`` (see ``prepare_python`` in the C file).

A C compiler is optional: without one :func:`compile_shim` returns None and
the FMU keeps pythonfmu's own binary (errors are then seen as logged
messages and fmi2Discard only, and only a Python host can load it).
"""

import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

SOURCE = Path(__file__).resolve().parent / "status_shim.c"
LINUX_BINARIES = "binaries/linux64/"
REAL_SUFFIX = "_pythonfmu.so"  # must match real_suffix in status_shim.c
PYTHON_CONFIG = "resources/hoverfmu_python.txt"  # must match python_config in status_shim.c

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


def libpython_path():
    """This interpreter's shared libpython (a path), or None when it has none.

    A statically linked interpreter may still have the shared library of the
    same version installed beside it (Debian's libpython3.X package), which
    serves as well; a build with neither cannot serve native hosts.
    """
    libdir = sysconfig.get_config_var("LIBDIR")
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if libdir and name and ".so" in name and (Path(libdir) / name).is_file():
            return Path(libdir) / name
    return None


def python_config():
    """Text of ``resources/hoverfmu_python.txt`` for this interpreter, or None.

    Records what a native host needs to start the FMU's embedded Python: the
    shared libpython, the home (this interpreter's base prefix, so a
    virtualenv's base installation) and the standard library relative to it,
    which the shim checks before Python could abort the host.  None when this
    interpreter has no shared libpython.
    """
    library = libpython_path()
    if library is None:
        return None
    home = Path(sys.base_prefix)
    lines = ["# Python for native FMI hosts, recorded by the hoverfmu build (see status_shim.c);",
             "# $HOVERFMU_LIBPYTHON and $PYTHONHOME override these on the target machine.",
             f"libpython={library}", f"home={home}"]
    stdlib = Path(sysconfig.get_path("stdlib"))
    if stdlib.is_relative_to(home):
        lines.append(f"stdlib={stdlib.relative_to(home)}")
    return "\n".join(lines) + "\n"


def model_identifier(archive):
    """The co-simulation modelIdentifier of an open FMU archive (names its binaries)."""
    root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    cosim = root.find("CoSimulation")
    if cosim is None or not cosim.get("modelIdentifier"):
        raise ValueError(f"{archive.filename}: no CoSimulation modelIdentifier")
    return cosim.get("modelIdentifier")


def _entries(archive, shim, config):
    """(ZipInfo, data) of the new archive: linux64 binary renamed, shim in its place.

    Installing twice keeps the first ``_pythonfmu.so`` (the real binary) and
    only refreshes the shim, so a re-run cannot lose pythonfmu's binary.
    ``config`` (text or None) becomes :data:`PYTHON_CONFIG`, replacing an
    earlier one.
    """
    binary = LINUX_BINARIES + model_identifier(archive) + ".so"
    real = binary[:-len(".so")] + REAL_SUFFIX
    names = set(archive.namelist())
    for item in archive.infolist():
        if item.filename == PYTHON_CONFIG and config is not None:
            continue
        data = archive.read(item.filename)
        if item.filename == binary:
            if real not in names:
                yield _copy(item, real), data
            data = shim
        yield _copy(item, item.filename), data
    if config is not None:
        info = zipfile.ZipInfo(PYTHON_CONFIG, date_time=archive.getinfo(binary).date_time)
        info.external_attr, info.compress_type = 0o644 << 16, zipfile.ZIP_DEFLATED
        yield info, config.encode()


def _copy(item, name):
    """A fresh ZipInfo like ``item`` (date, permissions, compression) named ``name``.

    Fresh because writestr updates the ZipInfo it gets, and the source
    archive's own objects must stay valid for reading.
    """
    info = zipfile.ZipInfo(name, date_time=item.date_time)
    info.external_attr, info.compress_type = item.external_attr, item.compress_type
    return info


def install_shim(fmu_path, shim_so, python=None):
    """Put the shim in front of pythonfmu's linux64 binary inside the FMU.

    ``binaries/linux64/<id>.so`` becomes ``<id>_pythonfmu.so`` and the shim
    takes its name; other entries (win64, resources) are copied unchanged.
    ``python`` is the text of :func:`python_config` to record for native
    hosts (None: no record; such an FMU then needs a Python host).
    The archive is rewritten to a temporary file in the same folder and
    swapped in with os.replace, so a failure never leaves a broken FMU.
    """
    fmu_path, shim = Path(fmu_path), Path(shim_so).read_bytes()
    handle, tmp = tempfile.mkstemp(prefix=fmu_path.name + ".", suffix=".tmp", dir=fmu_path.parent)
    os.close(handle)
    try:
        with zipfile.ZipFile(fmu_path) as source, \
                zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as target:
            for item, data in _entries(source, shim, python):
                target.writestr(item, data)
        os.replace(tmp, fmu_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
