"""The product does not lean on what measures it: no module a run goes through imports sievepack.studies.

The command line is the one place that dispatches to both (docs/layers.md)."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "sievepack"
DISPATCHERS = {"cli.py"}


def _imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            out += [module] + [f"{module}.{a.name}" for a in node.names]
    return out


def product_modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "studies" not in p.relative_to(PACKAGE).parts)


def test_no_product_module_imports_the_studies():
    for path in product_modules():
        if path.name in DISPATCHERS and path.parent == PACKAGE:
            continue
        bad = [name for name in _imports(path) if name.startswith("sievepack.studies")]
        assert not bad, f"{path.relative_to(ROOT)} imports {bad[0]}: a run must not need the studies"


def test_the_checker_sees_a_studies_import(tmp_path):
    """The check above can fail: it finds both spellings of the import."""
    one, two = tmp_path / "one.py", tmp_path / "two.py"
    one.write_text("from sievepack.studies.study import load_study\n")
    two.write_text("from sievepack import studies\n")
    assert any(n.startswith("sievepack.studies") for n in _imports(one))
    assert any(n.startswith("sievepack.studies") for n in _imports(two))


def test_nothing_is_left_under_the_old_names():
    for old in ("study", "accuracy", "impact_study", "paper", "bench", "demo"):
        assert not (PACKAGE / f"{old}.py").exists(), f"sievepack/{old}.py moved to sievepack/studies/"


def test_the_help_names_the_default_engine():
    """`sievepack --help` once said render and run drive LIGGGHTS; LAMMPS is the default."""
    from sievepack.cli import build_parser

    help_text = build_parser().format_help()
    for line in help_text.splitlines():
        if line.strip().startswith(("render", "run ")):
            assert "LAMMPS" in line and "the LIGGGHTS deck" not in line and "run LIGGGHTS" not in line, line
