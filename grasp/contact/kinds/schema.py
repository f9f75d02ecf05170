"""The contact kinds' part of the JSON Schemas: the ``model`` enums and the kinds' keys.

:func:`apply_to_schema` rewrites a schema's contact-model fragments from the registry:

- a fingertip/contact table (it has a ``"model"`` property next to the kinds' parameter
  keys): ``model`` lists :func:`~grasp.contact.kinds.file_names`, and every
  :class:`~grasp.contact.kinds.Parameter` of every kind is a property;
- a result's contact (``"model"`` without the parameter keys): ``model`` lists every name.

``grasp schema`` prints the shipped schema after this rewrite, and
``tests/contact/test_kinds.py`` checks that the shipped files are already rewritten; after
registering a kind, ``python -m grasp.contact.kinds.schema`` rewrites them.
"""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path
from typing import Any

from grasp.contact.kinds.registry import file_names, kind, names

#: The schemas with contact-model fragments (file stems in ``grasp/resources/schemas``).
SCHEMAS_WITH_MODELS = ("problem", "study", "solution")


def _parameter_property(key: str) -> dict[str, Any]:
    users = [n for n in names() if any(p.key == key for p in kind(n).parameters)]
    p = next(q for n in users for q in kind(n).parameters if q.key == key)
    required = [
        n
        for n in users
        if kind(n).in_files and any(q.key == key and q.required for q in kind(n).parameters)
    ]
    text = f"{p.description[0].upper()}{p.description[1:]} [{p.unit}]"
    if required:
        text += f"; required by model {', '.join(required)}"
    return {"type": "number", "description": text + ".", "exclusiveMinimum": 0}


def _file_model() -> dict[str, Any]:
    lines = "; ".join(f"{n}: {kind(n).equation}" for n in file_names())
    return {
        "type": "string",
        "description": f"Contact model ({lines}).",
        "enum": list(file_names()),
        "default": "power_law",
    }


def _result_model() -> dict[str, Any]:
    lines = "; ".join(f"{n} ({kind(n).summary})" for n in names())
    return {
        "type": "string",
        "description": f"Wrench model the solver used: {lines}.",
        "enum": list(names()),
    }


def _rewrite(properties: dict[str, Any]) -> dict[str, Any]:
    """One ``properties`` object with its model fragments from the registry (same order)."""
    keys = {p.key for n in names() for p in kind(n).parameters}
    is_file = "patch_force" in properties
    out: dict[str, Any] = {}
    for key, value in properties.items():
        if key in keys and is_file:
            continue  # written after "model", in registry order
        if key == "model":
            out[key] = _file_model() if is_file else _result_model()
            if is_file:
                for p in dict.fromkeys(q.key for n in names() for q in kind(n).parameters):
                    out[p] = _parameter_property(p)
            continue
        out[key] = value
    return out


def apply_to_schema(schema: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``schema`` with every contact-model fragment from the registry."""

    def walk(node: Any) -> Any:
        if isinstance(node, dict):
            props = node.get("properties")
            is_model = (
                isinstance(props, dict)
                and isinstance(props.get("model"), dict)
                and "point" in props["model"].get("enum", ())
            )
            out = {k: walk(v) for k, v in node.items()}
            if is_model:
                out["properties"] = _rewrite(out["properties"])
            return out
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node

    return walk(copy.deepcopy(schema))


def schema_text(schema: dict[str, Any]) -> str:
    """The text of a shipped schema file (two-space JSON, UTF-8, a final newline)."""
    return json.dumps(schema, indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Rewrite the shipped schema files from the registry (a developer's tool)."""
    from grasp.resources import schema, schema_path

    for name in SCHEMAS_WITH_MODELS:
        path = Path(schema_path(name))
        text = schema_text(apply_to_schema(schema(name)))
        if path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
            print(f"rewrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
