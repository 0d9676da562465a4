"""docs/scene-keys.md, every scene key with its default, kind and meaning, written from SCHEMA.

`python -m sievepack.scene_keys` rewrites the page; tests/sievepack/test_docs.py fails when the
committed page is not what the schema gives, so the page cannot drift from the code.
"""
from __future__ import annotations

from sievepack.scene import REPO, SCHEMA

PAGE = REPO / "docs" / "scene-keys.md"


def _default(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return f"{value:g}" if isinstance(value, float) else str(value)


def _kind(kind: str) -> str:
    return "one of " + ", ".join(f"`{c}`" for c in kind[len("choice:"):].split("|")) if kind.startswith("choice:") else kind


def markdown() -> str:
    lines = ["# Scene keys", "",
             "Every key a scene file (TOML) or `--set SECTION.KEY=VALUE` may give, with its default: the paper's base "
             "case (Dang & Meguid, Tables 1 and 3). Units are SI (m, s, kg, Pa), angles in degrees. A value outside "
             "its range, or a key not listed here, is refused with one line naming it. How scenes work: "
             "[scenes.md](scenes.md).", "",
             "Written by `python -m sievepack.scene_keys` from `SCHEMA` in sievepack/scene.py; do not edit by hand.", ""]
    for section, keys in SCHEMA.items():
        lines += [f"## [{section}]", "", "| key | default | kind | allowed | meaning |", "|---|---|---|---|---|"]
        for key, (default, kind, check, text) in keys.items():
            rule = getattr(check, "rule", "-") if check else "-"
            lines.append(f"| `{section}.{key}` | {_default(default)} | {_kind(kind)} | {rule} | {text.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)


def main() -> int:
    PAGE.write_text(markdown())
    print(f"wrote {PAGE.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
