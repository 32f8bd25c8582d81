"""Describe every known plugin: its stage(s) and its settings with defaults."""

import types
import typing
from pathlib import Path
from typing import Any

from traffic3d.core.errors import PluginError
from traffic3d.core.runtime.loader import known_names, resolve


def describe_plugins() -> list[dict[str, Any]]:
    """Every known plugin with its stages, origin and settings (name, type, default and description), for
    `traffic3d plugins`; one that cannot be loaded is listed with its error."""
    entries: list[dict[str, Any]] = []
    for name in known_names():
        try:
            spec = resolve(name)
        except PluginError as exc:
            entries.append({"name": name, "stages": [], "origin": "?", "fields": [], "error": str(exc)})
            continue
        fields = [
            {
                "name": field_name,
                "type": _type_name(info.annotation),
                "default": "(required)"
                if info.is_required()
                else info.get_default(call_default_factory=True),
                "description": info.description or "",
            }
            for field_name, info in spec.config_model.model_fields.items()
        ]
        entries.append({"name": spec.name, "stages": spec.stages, "origin": spec.origin, "fields": fields})
    return entries


def _type_name(annotation: object) -> str:
    """A settings type as a user reads it: `path | None`, `'mog2' | 'knn'`, `list[float]`."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join("None" if a is type(None) else _type_name(a) for a in args)
    if origin is not None:
        name = getattr(origin, "__name__", str(origin))
        return f"{name}[{', '.join(_type_name(a) for a in args)}]" if args else name
    if annotation is Path or (isinstance(annotation, type) and issubclass(annotation, Path)):
        return "path"
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "").replace("pathlib.", "")
