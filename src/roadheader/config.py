"""The validating layer under the machine and scenario files: TOML reading, presets, one-line errors.

Both file kinds are TOML validated by pydantic models declared with
:class:`Strict` (unknown keys are errors, numbers must be finite numbers,
strings are not coerced to numbers).  A validation failure becomes one
:class:`~roadheader.errors.InputError` line naming the file, the dotted key,
what was given and what would be valid (the field's description).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from .errors import InputError

M = TypeVar("M", bound=BaseModel)


class Strict(BaseModel):
    """Base of every file model: no unknown keys, no NaN/inf, no str->number coercion."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


def preset_names(kind: str) -> list[str]:
    """Names of the shipped presets of ``kind`` ("machine" or "scenario")."""
    folder = resources.files("roadheader") / "presets"
    suffix = f".{kind}.toml"
    return sorted(p.name[: -len(suffix)] for p in folder.iterdir() if p.name.endswith(suffix))


def read_toml(spec: str | Path, kind: str) -> tuple[dict[str, Any], str, bool]:
    """Read a TOML file or a preset of ``kind``.

    ``spec`` is a path, or a preset name when no file of that name exists.
    Returns ``(data, source, is_preset)`` where ``source`` names the file in messages.
    """
    path = Path(spec)
    if path.is_file():
        source, is_preset = str(path), False
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{source}: cannot read {kind} file: {exc}") from None
    elif str(spec) in preset_names(kind):
        source, is_preset = f"preset {spec}", True
        text = (resources.files("roadheader") / "presets" / f"{spec}.{kind}.toml").read_text(encoding="utf-8")
    else:
        presets = ", ".join(preset_names(kind))
        what = "no such file" if path.suffix or "/" in str(spec) else "no such file or preset"
        raise InputError(f"{spec}: {what}; give a {kind} TOML file or one of the presets: {presets}")
    try:
        return tomllib.loads(text), source, is_preset
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: {exc}") from None


def _description(model: type[BaseModel], loc: tuple) -> str | None:
    """The ``Field(description=...)`` of the field at ``loc``, walking nested models."""
    current: Any = model
    found = None
    for part in loc:
        fields = getattr(current, "model_fields", None)
        if not fields or not isinstance(part, str) or part not in fields:
            continue
        info = fields[part]
        found = info.description or found
        current = _inner_model(info.annotation)
    return found


def _inner_model(annotation: Any) -> Any:
    """The BaseModel inside ``X | None``, ``list[X]``, ``dict[str, X]``; else the annotation."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        inner = _inner_model(arg)
        if isinstance(inner, type) and issubclass(inner, BaseModel):
            return inner
    return annotation


def validate(model: type[M], data: dict[str, Any], source: str, tags: frozenset[str] = frozenset()) -> M:
    """Validate ``data`` against ``model``; failures become one-line :class:`InputError`.

    ``tags`` are the discriminator values of tagged unions in ``model``; pydantic puts
    them in error locations, and they are dropped so the location is the file's key.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = tuple(p for p in err["loc"] if p not in tags)
        key = ".".join(str(p) for p in loc) or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            allowed = _allowed_keys(model, loc[:-1])
            msg = f"unknown key; valid keys here: {allowed}"
        elif err["type"] == "missing":
            msg = "missing required key"
        elif msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        else:
            msg = f"{msg} (got {err['input']!r})"
        desc = _description(model, loc)
        extra = f"; expected: {desc}" if desc and err["type"] != "extra_forbidden" else ""
        raise InputError(f"{source}: {key}: {msg}{extra}") from None


def _allowed_keys(model: type[BaseModel], loc: tuple) -> str:
    current: Any = model
    for part in loc:
        fields = getattr(current, "model_fields", None)
        if fields and isinstance(part, str) and part in fields:
            current = _inner_model(fields[part].annotation)
    fields = getattr(current, "model_fields", {})
    return ", ".join(fields) if fields else "(none)"
