"""The package's layers import only downward (read from the source, so a new import that breaks them fails here).

    hoverfmu.fmus                   the FMUs; knows nothing of the master
    hoverfmu.cosim.master           a generic fixed-step master (knows nothing of insects)
    hoverfmu.cosim.hover            scenarios, reference solver, metrics, results, SSP, build cache
    hoverfmu.cosim.verification     traces and verify      } neither imports the other
    hoverfmu.cosim.studies          sweeps, tuning, stability, reproduce, beyond, plot }
    hoverfmu.cosim.cli, hoverfmu.cosim (the API)   on top

The code an FMU carries (fmus/common, the model files, fmus/_pythonfmu) imports
only relatively and from the standard library, so that a built FMU runs only
what is packed into it.
"""

import ast
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ALLOWED = {
    # layer: the layers it may import
    "master": {"master", "fmus.common.blocks", "fmus.compiler"},  # generic signal blocks; a C compiler
    "hover": {"master", "hover", "fmus"},
    "verification": {"master", "hover", "verification", "fmus"},
    "studies": {"master", "hover", "studies", "fmus"},
}
PACKED = [REPO / "fmus" / "common", *(REPO / "fmus" / folder for folder in
                                      ("plant", "es_controller", "pid_controller", "transport_delay", "gaussian_noise"))]


def imports(path):
    """The absolute module names a file imports (relative ones resolved against its package)."""
    package = ".".join(("hoverfmu",) + path.relative_to(REPO).with_suffix("").parts[:-1])
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                yield ".".join(base + ([node.module] if node.module else []))
            else:
                yield node.module


def layer_of(module):
    """'master', 'fmus', 'fmus.common.blocks', ... of a hoverfmu module name, None outside hoverfmu."""
    parts = module.split(".")
    if parts[:2] == ["hoverfmu", "fmus"]:
        for generic in ("fmus.common.blocks", "fmus.compiler"):
            if module.startswith(f"hoverfmu.{generic}"):
                return generic
        return "fmus"
    if parts[:2] == ["hoverfmu", "cosim"] and len(parts) > 2:
        return parts[2]
    return "cosim-top" if module == "hoverfmu.cosim" else None


@pytest.mark.parametrize("layer", ALLOWED)
def test_each_cosim_layer_imports_only_downward(layer):
    wrong = []
    for path in sorted((REPO / "cosim" / layer).glob("*.py")):
        for module in imports(path):
            target = layer_of(module)
            if target is None:
                continue
            allowed = ALLOWED[layer]
            if target not in allowed and not (target.startswith("fmus.") and "fmus" in allowed):
                wrong.append(f"{path.relative_to(REPO)} imports {module}")
    assert wrong == []


def test_the_fmus_know_nothing_of_the_master():
    wrong = [f"{path.relative_to(REPO)} imports {module}" for path in sorted((REPO / "fmus").rglob("*.py"))
             for module in imports(path) if module.startswith("hoverfmu.cosim")]
    assert wrong == []


def test_the_code_an_fmu_carries_imports_only_itself_and_the_standard_library():
    stdlib = sys.stdlib_module_names
    wrong = []
    for folder in PACKED:
        for path in sorted(folder.glob("*.py")):
            tree = ast.parse(path.read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.level:
                    continue
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module] if isinstance(node, ast.ImportFrom) else []
                wrong += [f"{path.relative_to(REPO)} imports {n}" for n in names if n.split(".")[0] not in stdlib]
    assert wrong == []
