"""postproc stands on its own: it reads dumps, logs and plans, and never imports the code that writes them."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("package, allowed", [("gsd", {"gsd"}), ("postproc", {"gsd", "postproc"})])
def test_imports_point_down_the_layers(package, allowed):
    ours = {"gsd", "postproc", "sievepack"}
    for path in sorted((ROOT / package).glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                top = name.split(".")[0]
                assert top not in ours or top in allowed, f"{path.name} imports {name}"
