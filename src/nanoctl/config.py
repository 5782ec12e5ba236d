"""Validated configuration: pydantic models, file loading and dotted ``--set`` overrides.

Every experiment and the ``simulate`` command describe their inputs as
:class:`StrictModel` subclasses: unknown keys are errors (with a "did you mean"),
types are strict (no ``true`` for an integer, no ``'2'`` for a number), floats are
finite, and values are range checked. :func:`apply_overrides` applies
``KEY=VALUE`` strings by dotted key; :func:`validate` turns pydantic's errors into
one :class:`ConfigError` line naming the key, the value and what is allowed.
:func:`describe_fields` gives each key's default with its unit and meaning (for
``nanoctl config``).
"""

from __future__ import annotations

import difflib
import inspect
import io
import json
import math
import tokenize
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from nanoctl.errors import ConfigError

__all__ = ["StrictModel", "apply_overrides", "validate", "load_config_file", "parse_value", "describe_fields",
           "suggest", "to_commented_toml"]

M = TypeVar("M", bound=BaseModel)


def _is_tuple(annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    if origin is tuple:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_is_tuple(a) for a in typing.get_args(annotation))
    return False


class StrictModel(BaseModel):
    """Base of all configuration models: frozen, no unknown keys, strict types, finite floats.

    Strict: an integer key takes an integer only (not ``true`` or ``'2'`` or ``2.0``), a number key an
    integer or a float (not a string or a boolean); ``inf`` and ``nan`` are refused everywhere. Lists
    are accepted where a tuple is declared (TOML, YAML and JSON have no tuples).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True, strict=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _lists_as_tuples(cls, data: Any) -> Any:
        if isinstance(data, dict):
            fix = {k: tuple(v) for k, v in data.items()
                   if isinstance(v, list) and k in cls.model_fields and _is_tuple(cls.model_fields[k].annotation)}
            if fix:
                data = {**data, **fix}
        return data


def parse_value(text: str) -> Any:
    """Parse the VALUE of ``KEY=VALUE``: a TOML value (``3``, ``1e-3``, ``true``, ``[1, 2]``, ``"s"``), else YAML
    (``.inf``, ``[a, b]``, ``null``), else the text itself as a string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except (tomllib.TOMLDecodeError, ValueError):
        pass
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Return a copy of ``data`` with each ``a.b.c=VALUE`` applied.

    Raises
    ------
    ConfigError
        When an override has no ``=`` or names a key path through a non-mapping.
    """
    out = json.loads(json.dumps(data))
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"--set expects KEY=VALUE, got {item!r}.")
        key, _, raw = item.partition("=")
        key = key.strip()
        if not key:
            raise ConfigError(f"--set expects KEY=VALUE with a non-empty KEY, got {item!r}.")
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            nxt = node.get(part) if isinstance(node, dict) else None
            if nxt is None:
                nxt = {}
                node[part] = nxt
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {key}: '{part}' is a value, not a section.")
            node = nxt
        node[parts[-1]] = parse_value(raw)
    return out


def suggest(word: str, choices: list[str] | tuple[str, ...]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to ``word``, or ``""`` when none is close."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The sub-model reached by following ``loc`` from ``model`` (None when the path leaves the models)."""
    for part in loc:
        f = model.model_fields.get(part) if isinstance(part, str) else None
        if f is None:
            return None
        sub = f.annotation
        if not (inspect.isclass(sub) and issubclass(sub, BaseModel)):
            return None
        model = sub
    return model


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


_TYPE_HELP = {"int_type": "an integer is required", "float_type": "a number is required",
              "bool_type": "true or false is required", "string_type": "a string is required",
              "finite_number": "a finite number is required (no inf or nan)",
              "list_type": "a list is required", "tuple_type": "a list is required",
              "model_type": "a section (table) is required", "dict_type": "a section (table) is required"}


def _format_error(err: ValidationError, model: type[BaseModel]) -> str:
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "<root>"
    msg = first["msg"]
    if first["type"] == "extra_forbidden":
        parent = _model_at(model, tuple(first["loc"][:-1]))
        hint = suggest(str(first["loc"][-1]), tuple(parent.model_fields)) if parent is not None else ""
        return f"unknown configuration key '{loc}' (value {_short(first.get('input'))}){hint}."
    if first["type"] in _TYPE_HELP:
        msg = f"{_TYPE_HELP[first['type']]}, got {type(first.get('input')).__name__}"
    return f"configuration key '{loc}' = {_short(first.get('input'))}: {msg}."


def validate(model: type[M], data: dict[str, Any]) -> M:
    """Validate ``data`` against ``model``; raise :class:`ConfigError` with one clear line."""
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(err, model)) from None


def load_config_file(path: str | Path) -> dict[str, Any]:
    """Read a TOML or YAML configuration file into a dict."""
    p = Path(path)
    try:
        if not p.is_file():
            raise ConfigError(f"configuration file '{p}' does not exist (or is not a file).")
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"configuration file '{p}' cannot be read: {exc.strerror or exc}.") from None
    if len(raw) > 10_000_000:
        raise ConfigError(f"configuration file '{p}' is {len(raw)} bytes; at most 10 MB is allowed.")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"configuration file '{p}' is not UTF-8 text (byte {exc.start}); "
                          "save it as UTF-8.") from None
    try:
        if p.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(text)
        elif p.suffix.lower() in (".yaml", ".yml", ".json"):
            data = yaml.safe_load(text)
        else:
            raise ConfigError(f"configuration file '{p}': suffix must be .toml, .yaml, .yml or .json.")
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - parser errors of two libraries, reported as one line
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError(f"configuration file '{p}' cannot be parsed: {first}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"configuration file '{p}' must hold a mapping at the top level.")
    return data


# ------------------------------------------------------------------ description (``nanoctl config``)
def _field_comments(model: type[BaseModel]) -> dict[str, str]:
    """Trailing ``# [unit], meaning`` comment of each field line in the class bodies of ``model``'s MRO."""
    out: dict[str, str] = {}
    for cls in reversed(model.__mro__):
        if not (inspect.isclass(cls) and issubclass(cls, BaseModel)) or cls in (BaseModel, StrictModel):
            continue
        try:
            src = inspect.getsource(cls)
        except (OSError, TypeError):
            continue
        field_at: dict[int, str] = {}
        prev = None
        try:
            for tok in tokenize.generate_tokens(io.StringIO(src).readline):
                if (tok.type == tokenize.OP and tok.string == ":" and prev is not None and prev.type == tokenize.NAME
                        and prev.start[1] == 4 and prev.string in cls.model_fields):
                    field_at[prev.start[0]] = prev.string
                if tok.type == tokenize.COMMENT and tok.start[0] in field_at:
                    out[field_at[tok.start[0]]] = tok.string.lstrip("#").strip()
                if tok.type not in (tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT):
                    prev = tok
        except (tokenize.TokenError, IndentationError, SyntaxError):
            continue
    return out


def describe_fields(model: type[BaseModel], prefix: str = "",
                    defaults: dict[str, Any] | None = None) -> list[tuple[str, Any, str]]:
    """``(dotted key, default, "unit and meaning")`` of every key of ``model``, sections recursively."""
    comments = _field_comments(model)
    if defaults is None:
        defaults = model().model_dump(mode="json")
    rows: list[tuple[str, Any, str]] = []
    for name, f in model.model_fields.items():
        sub = f.annotation
        if inspect.isclass(sub) and issubclass(sub, BaseModel):
            rows += describe_fields(sub, prefix + name + ".", defaults[name])
            continue
        text = f.description or comments.get(name, "")
        rows.append((prefix + name, defaults[name], text))
    return rows


def _section_notes(model: type[BaseModel], prefix: str = "") -> dict[str, str]:
    """Dotted section name -> the parent's comment on it, else the first line of the section's docstring."""
    comments = _field_comments(model)
    out: dict[str, str] = {}
    for name, f in model.model_fields.items():
        sub = f.annotation
        if inspect.isclass(sub) and issubclass(sub, BaseModel):
            doc = inspect.cleandoc(sub.__dict__.get("__doc__") or "").splitlines()
            out[prefix + name] = f.description or comments.get(name) or (doc[0] if doc else "")
            out.update(_section_notes(sub, prefix + name + "."))
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"non-finite default {v!r} has no TOML form here")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def to_commented_toml(model: type[BaseModel], *, header: dict[str, Any] | None = None,
                      title: str = "") -> str:
    """Every key of ``model`` with its default as TOML, each line commented with its unit and meaning.

    Keys whose default is ``None`` (TOML has no null) appear as commented-out lines.
    """
    lines = [f"# {t}" for t in title.splitlines()] if title else []
    for k, v in (header or {}).items():
        lines.append(f"{k} = {_toml_value(v)}")
    sections: dict[str, list[str]] = {}
    for key, default, text in describe_fields(model):
        section, _, leaf = key.rpartition(".")
        note = f"  # {text}" if text else ""
        line = f"# {leaf} = (none by default){note}" if default is None else f"{leaf} = {_toml_value(default)}{note}"
        sections.setdefault(section, []).append(line)
    lines += sections.pop("", [])
    notes = _section_notes(model)
    for section, body in sections.items():
        note = f"  # {notes[section]}" if notes.get(section) else ""
        lines += ["", f"[{section}]{note}", *body]
    return "\n".join(lines) + "\n"
