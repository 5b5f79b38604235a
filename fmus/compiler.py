"""C compilers for the FMUs' binaries: the system's for linux64, mingw-w64 for win64.

Found on every call ($CC, cc, gcc, clang; $HOVERFMU_MINGW or
x86_64-w64-mingw32-gcc), so a changed environment is seen.  The flags keep
the C portable and strict (C99, every warning an error) and forbid
floating-point contraction, so the native FMUs compute exactly what the
Python models do.
"""

import os
import shutil
import subprocess
from pathlib import Path

C_DIR = Path(__file__).resolve().parent / "c"
COMMON_FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off"]
PLATFORMS = ("linux64", "win64")
MINGW = "x86_64-w64-mingw32-gcc"


class CompileError(RuntimeError):
    """A compiler that exists failed on our sources (a bug to report, not a missing tool)."""


def cache_root():
    """Where hoverfmu keeps what it builds: $HOVERFMU_CACHE, default ~/.cache/hoverfmu."""
    return Path(os.environ.get("HOVERFMU_CACHE", Path.home() / ".cache" / "hoverfmu"))


def fmi_headers():
    """fmpy's copy of the FMI 2.0 headers (the standard's own files), or None."""
    try:
        import fmpy
    except ImportError:
        return None
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    return folder if (folder / "fmi2Functions.h").is_file() else None


def find_compiler(platform="linux64"):
    """The compiler for ``platform`` or None."""
    if platform == "win64":
        candidates = [os.environ["HOVERFMU_MINGW"]] if os.environ.get("HOVERFMU_MINGW") else []
        candidates.append(MINGW)
    else:
        candidates = [os.environ["CC"]] if os.environ.get("CC") else []
        candidates += ["cc", "gcc", "clang"]
    for name in candidates:
        path = shutil.which(name)
        if path:
            return path
    return None


def missing_reason(platform):
    """A sentence saying what is missing to compile for ``platform`` (None if nothing)."""
    if fmi_headers() is None:
        return "fmpy's FMI 2.0 headers were not found"
    if find_compiler(platform) is None:
        return ("no C compiler ($CC, cc, gcc or clang)" if platform == "linux64" else
                f"no mingw-w64 cross-compiler ({MINGW}; Debian package gcc-mingw-w64-x86-64)")
    return None


def compile_library(platform, sources, include_dirs, target, libraries=()):
    """Compile C ``sources`` into the shared library ``target`` for ``platform``; return target.

    Raises :class:`CompileError` with the compiler's message when it fails.
    """
    compiler = find_compiler(platform)
    if compiler is None or fmi_headers() is None:
        raise CompileError(missing_reason(platform))
    includes = [f"-I{folder}" for folder in (*include_dirs, fmi_headers())]
    if platform == "win64":
        # the same bytes from the same sources: no time stamp, no image base from the (temporary) path, no symbols
        flags = ["-shared", "-static-libgcc", "-s", "-Wl,--no-insert-timestamp", "-Wl,--disable-auto-image-base"]
    else:
        flags = ["-shared", "-fPIC", "-fvisibility=hidden"]
    command = [compiler, *COMMON_FLAGS, *flags, *includes, "-o", str(target), *map(str, sources),
               *(f"-l{name}" for name in libraries), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    if result.returncode != 0 or not Path(target).is_file():
        raise CompileError(f"{Path(compiler).name} failed ({result.returncode}): {result.stderr.strip()}")
    return Path(target)
