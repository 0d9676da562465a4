"""The one Jinja environment: templates/ at the top of the repository, strict about missing values."""
from __future__ import annotations

from pathlib import Path

import jinja2

def _template_dir() -> Path:
    """templates/ beside the package in a source tree (and an editable install); sievepack/templates/ in an
    installed one (pyproject.toml installs templates/ there, as the package sievepack.templates)."""
    package = Path(__file__).resolve().parent
    source = package.parent / "templates"
    return source if source.is_dir() else package / "templates"


TEMPLATE_DIR = _template_dir()

_env = jinja2.Environment(
    loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
    undefined=jinja2.StrictUndefined,
    keep_trailing_newline=True,
    trim_blocks=True,
    lstrip_blocks=True,
    autoescape=False,
)


def _comment(value) -> str:
    """Text for a deck comment: one line, so no value can start a command of its own.

    Double quotes become single ones (LAMMPS reads a triple quote as the start of a multi-line
    string, even in a comment) and a trailing '&' goes (it would join the next line to the comment).
    """
    return " ".join(str(value).replace('"', "'").split()).rstrip("&").rstrip()


def _numbers(values) -> str:
    """A row of numbers as a deck writes them: 10 significant digits, space-separated."""
    return " ".join(f"{v:.10g}" for v in values)


def _matrix(rows) -> str:
    """A per-type-pair matrix, one row per line ('&' continues a LIGGGHTS command)."""
    return " &\n    ".join(_numbers(row) for row in rows)


_env.filters["comment"] = _comment
_env.filters["numbers"] = _numbers
_env.filters["matrix"] = _matrix


def render(template: str, **context) -> str:
    return _env.get_template(template).render(**context)
