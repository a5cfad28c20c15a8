"""docs/design.md, "Layers": each layer imports only the layers above it."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "pathfollow"
ORDER = ["geometry", "robots", "plants", "control", "simulation", "scenario", "sweep", "io", "plots", "view", "paper", "studies",
         "tuning",
         "cli"]


def imported_layers(path: Path) -> set[str]:
    layer_of = set(ORDER)
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            parts = path.relative_to(SRC).parts
            base = list(parts[:-1])[: len(parts) - node.level]
            target = (base + (node.module.split(".") if node.module else []))
            if target and target[0] in layer_of:
                found.add(target[0])
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and node.module.startswith("pathfollow."):
            found.add(node.module.split(".")[1])
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("pathfollow."):
                    found.add(a.name.split(".")[1])
    return found


@pytest.mark.parametrize("layer", ORDER)
def test_layer_imports_only_layers_above(layer):
    allowed = set(ORDER[: ORDER.index(layer) + 1])
    for f in (SRC / layer).rglob("*.py"):
        bad = imported_layers(f) - allowed
        assert not bad, f"{f.relative_to(SRC)} imports {sorted(bad)}, below the {layer} layer"
