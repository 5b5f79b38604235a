"""Build the hoverfmu FMUs with pythonfmu and complete their model descriptions.

Each FMU packs its model file, the shared ``fmus/common`` package (equations,
species data, FMI plumbing) and pythonfmu's own Python files, so it imports
nothing from this repository at run time.  pythonfmu 0.7 writes no units, so
the model description is completed here from each model's ``VARIABLES`` table:
a ``unit`` on every physical Real and the matching ``UnitDefinitions``.

With a C compiler the status shim goes in front of pythonfmu's binary and the
building interpreter's libpython and home are recorded, so the FMUs also load
in native (C/C++) hosts; without one they need a Python host.
"""

import importlib
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from pythonfmu.builder import FmuBuilder

from fmus.common.fmi import UNITS
from fmus.shim import compile_shim, install_shim, python_config

FMUS_DIR = Path(__file__).resolve().parent
MODELS = {
    # model name: (folder, module path)
    "FlappingPlant": ("plant", "fmus.plant.FlappingPlant"),
    "EsController": ("es_controller", "fmus.es_controller.EsController"),
    "PidController": ("pid_controller", "fmus.pid_controller.PidController"),
}
BLOCKS = {
    # FMUs of the master's function blocks, built on demand (hoverfmu export-ssp)
    "TransportDelay": ("transport_delay", "fmus.transport_delay.TransportDelay"),
    "GaussianNoise": ("gaussian_noise", "fmus.gaussian_noise.GaussianNoise"),
}
ALL_MODELS = {**MODELS, **BLOCKS}
FMU_OPTIONS = dict(canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def model_class(name):
    """The Python class of a model, for its ``VARIABLES`` table."""
    module = importlib.import_module(ALL_MODELS[name][1])
    return getattr(module, name)


def _stage_common(stage):
    """Copy the shared package to stage/fmus so the FMU imports it as ``fmus.common``."""
    package = stage / "fmus"
    (package / "common").mkdir(parents=True)
    shutil.copy2(FMUS_DIR / "__init__.py", package / "__init__.py")
    for source in (FMUS_DIR / "common").glob("*.py"):
        shutil.copy2(source, package / "common" / source.name)
    return package


def _complete_description(description_xml, variables):
    """Return the model description with units, UnitDefinitions and InitialUnknowns."""
    root = ElementTree.fromstring(description_xml)
    units = {v.name: v.unit for v in variables if v.unit}
    for scalar in root.iter("ScalarVariable"):
        unit = units.get(scalar.get("name"))
        real = scalar.find("Real")
        if unit and real is not None:
            real.set("unit", unit)
    used = sorted(set(units.values()))
    definitions = ElementTree.Element("UnitDefinitions")
    for name in used:
        unit = ElementTree.SubElement(definitions, "Unit", name=name)
        ElementTree.SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNITS[name].items()})
    # Schema order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
    if used:  # the schema wants at least one Unit in UnitDefinitions
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, definitions)
    # Outputs are 'calculated' at initialization, so FMI 2.0 wants them listed here too.
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        initial = ElementTree.SubElement(structure, "InitialUnknowns")
        for unknown in outputs:
            ElementTree.SubElement(initial, "Unknown", index=unknown.get("index"))
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True)


def _rewrite_description(fmu_path, variables):
    """Replace modelDescription.xml inside the FMU archive (atomically)."""
    tmp = fmu_path.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(fmu_path) as source, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = _complete_description(data, variables)
            target.writestr(item.filename, data)
    os.replace(tmp, fmu_path)


def build_fmu(name, out_dir, shim=None):
    """Build one FMU into ``out_dir``; return its path (written atomically).

    ``shim`` is a compiled status shim (:func:`fmus.shim.compile_shim`) to put
    in front of pythonfmu's Linux binary, or None to keep that binary alone.
    With the shim, this interpreter's libpython and home are recorded for
    native hosts (:func:`fmus.shim.python_config`).
    """
    if name not in ALL_MODELS:
        raise KeyError(f"unknown FMU {name!r}; choose one of {', '.join(ALL_MODELS)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    folder, _ = ALL_MODELS[name]
    script = FMUS_DIR / folder / f"{name}.py"
    with tempfile.TemporaryDirectory(prefix="hoverfmu_build_") as tmp:
        staged = _stage_common(Path(tmp))
        documentation = Path(tmp) / "documentation"
        documentation.mkdir()
        for extra in (FMUS_DIR / folder).glob("*"):
            if extra.suffix in (".md", ".csv"):  # the readme and the reference result
                shutil.copy2(extra, documentation / extra.name)
        built = Path(FmuBuilder.build_FMU(script, dest=Path(tmp) / "out", project_files=[staged],
                                          documentation_folder=documentation, **FMU_OPTIONS))
        _rewrite_description(built, model_class(name).VARIABLES)
        if shim is not None:
            install_shim(built, shim, python_config())
        target = out_dir / f"{name}.fmu"
        partial = target.with_suffix(".fmu.part")
        shutil.move(str(built), str(partial))
        os.replace(partial, target)
    return target


def build_all(out_dir, names=tuple(MODELS)):
    """Build the FMUs ``names`` (default: the three models) into ``out_dir``.

    With a C compiler each gets the status shim and loads in native hosts too.
    Returns {name: path}.  Without a compiler the FMUs still work in Python
    hosts; their errors then arrive as logged messages with fmi2OK/fmi2Discard
    statuses.  Either limitation is printed as a ``note:`` line.
    """
    with tempfile.TemporaryDirectory(prefix="hoverfmu_shim_") as tmp:
        shim = compile_shim(tmp)
        if shim is None:
            print("note: no C compiler: FMUs built without the status shim; they need a Python host "
                  "(fmpy or another Python master), and their errors are logged while calls return "
                  "fmi2OK/fmi2Discard")
        elif python_config() is None:
            print("note: this Python has no shared libpython: the FMUs need a Python host "
                  "(native C/C++ hosts cannot start their embedded Python)")
        return {name: build_fmu(name, out_dir, shim) for name in names}


def build_all_isolated(out_dir, names=tuple(MODELS)):
    """:func:`build_all` in a child interpreter; return {name: path}.

    pythonfmu's builder imports each model module under its bare name and
    leaves it in ``sys.modules``; a process that later loads the FMUs would
    share those modules with pythonfmu's runtime, which has been seen to
    corrupt the heap at exit.  Building in a child process keeps the two apart.
    """
    import subprocess
    import sys

    out_dir = Path(out_dir)
    result = subprocess.run([sys.executable, "-m", "fmus.build", str(out_dir), *names],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"building the FMUs failed: {result.stderr.strip().splitlines()[-1:]}")
    for line in result.stdout.splitlines():
        if line.startswith("note:"):
            print(line)
    return {name: out_dir / f"{name}.fmu" for name in names}


if __name__ == "__main__":
    import sys

    for model, path in build_all(sys.argv[1], tuple(sys.argv[2:]) or tuple(MODELS)).items():
        print(f"{model}: {path}")
