"""The one Jinja environment: templates/ at the top of the repository, strict about missing values."""
from __future__ import annotations

from pathlib import Path

import jinja2

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"

_env = jinja2.Environment(
    loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
    undefined=jinja2.StrictUndefined,
    keep_trailing_newline=True,
    trim_blocks=True,
    lstrip_blocks=True,
    autoescape=False,
)


def _comment(value) -> str:
    """Text for a deck comment: one line, so no value can start a command of its own."""
    return " ".join(str(value).split())


_env.filters["comment"] = _comment


def render(template: str, **context) -> str:
    return _env.get_template(template).render(**context)
