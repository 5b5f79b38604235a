"""What a native (C/C++) host needs to run a pythonfmu-kind FMU: the libpython and home to load.

The pythonfmu kind's binary (``fmus/c/python_loader.c``) reads this record
from ``resources/hoverfmu_python.txt`` when the process has no Python.
"""

import sys
import sysconfig
from pathlib import Path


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


def python_record():
    """Text of ``resources/hoverfmu_python.txt`` for this interpreter, or None without a shared libpython.

    Records the shared libpython, the home (this interpreter's base prefix, so
    a virtualenv's base installation) and the standard library relative to it,
    which the loader checks before Python could abort the host.
    """
    library = libpython_path()
    if library is None:
        return None
    home = Path(sys.base_prefix)
    lines = ["# Python for native FMI hosts, recorded by the hoverfmu build (fmus/c/python_loader.c);",
             "# $HOVERFMU_LIBPYTHON and $PYTHONHOME override these on the target machine.",
             f"libpython={library}", f"home={home}"]
    stdlib = Path(sysconfig.get_path("stdlib"))
    if stdlib.is_relative_to(home):
        lines.append(f"stdlib={stdlib.relative_to(home)}")
    return "\n".join(lines) + "\n"
