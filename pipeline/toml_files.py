"""The TOML files of a campaign (run.toml, campaign.toml, calibrations.toml): reading one,
its values as JSON values, and the problems of its content (non-finite numbers, the JSON
Schema in ``raw_schema/``), collected so that one message lists every problem of a file.

Shared by :mod:`pipeline.manifest` and :mod:`pipeline.calibrations`, which own what the files
mean.
"""
from __future__ import annotations

import datetime as dt
import math
import tomllib
from pathlib import Path
from typing import Any

import jsonschema

import raw_schema
from pipeline.errors import ManifestError

#: how a schema bound reads in a message
_BOUNDS = {
    "exclusiveMinimum": "greater than",
    "minimum": "at least",
    "maximum": "at most",
    "exclusiveMaximum": "less than",
}


class Problems:
    """Collects (field, message) pairs so one message can list every problem of a file."""

    def __init__(self, file: Path | str):
        self.file = file
        self.items: list[tuple[str, str]] = []

    def add(self, field: str, message: str) -> None:
        self.items.append((field, message))

    def raise_if_any(self) -> None:
        if not self.items:
            return
        field, message = self.items[0]
        if len(self.items) > 1:
            rest = "; ".join(f"{f or '(top level)'}: {m}" for f, m in self.items[1:])
            message = f"{message}; also {rest}"
        raise ManifestError(self.file, field, message)


def load_toml(path: Path, display: str | None = None) -> tuple[dict[str, Any], str]:
    """Parse a TOML file; a syntax error becomes a :class:`ManifestError` with the line.

    A UTF-8 byte-order mark (Windows editors write one) is dropped: TOML forbids it, and a lab
    cannot see it in the editor that wrote it.
    """
    display = display or str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ManifestError(display, "", "file not found") from None
    except UnicodeDecodeError as exc:
        raise ManifestError(display, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:  # permissions, a folder where a file is meant, an I/O error
        raise ManifestError(display, "", f"cannot be read: {os_reason(exc)}") from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise ManifestError(display, "", f"TOML syntax error: {exc}") from None


def json_values(value: Any) -> Any:
    """TOML values as JSON values: datetimes, dates and times become ISO 8601 strings."""
    if isinstance(value, dict):
        return {k: json_values(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_values(v) for v in value]
    if isinstance(value, dt.datetime | dt.date | dt.time):
        return value.isoformat()
    return value


def value_problems(value: Any, problems: Problems, field: str = "") -> None:
    """Refuse NaN and infinity anywhere: no manifest number means either.

    TOML has ``nan`` and ``inf``; JSON, which the schemas describe, has neither, and NaN passes
    every schema bound (each comparison with it is false). This is the one rule for every
    numeric field, nested or not.
    """
    if isinstance(value, dict):
        for key, item in value.items():
            value_problems(item, problems, f"{field}.{key}" if field else key)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            value_problems(item, problems, f"{field}[{i}]")
    elif isinstance(value, float) and not math.isfinite(value):
        problems.add(field, f"{value!r} is not a finite number")


def _field_path(path) -> str:
    """jsonschema's deque path as ``sensors[2].unit``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def schema_problems(data: dict[str, Any], schema_name: str, problems: Problems) -> None:
    validator = jsonschema.Draft202012Validator(raw_schema.load(schema_name))
    for error in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        # an if/then failure reports the inner error; the best of its context is the clearest
        best = jsonschema.exceptions.best_match([error]) or error
        if isinstance(best.instance, float) and not math.isfinite(best.instance):
            continue  # reported once, by value_problems
        field = _field_path(best.absolute_path)
        message = best.message
        if best.validator == "required":  # name the missing field itself, not its table
            missing = [p for p in best.validator_value if p not in best.instance]
            field = f"{field}.{missing[0]}" if field else missing[0]
            message = "required field is missing"
        elif best.validator == "additionalProperties":
            extra = [k for k in best.instance if k not in best.schema.get("properties", {})]
            field = f"{field}.{extra[0]}" if field else extra[0]
            message = f"unknown field (see raw_schema/{schema_name}.schema.json for the allowed ones)"
        elif best.validator in _BOUNDS:
            message = f"{best.instance!r} must be {_BOUNDS[best.validator]} {best.validator_value}"
        elif best.validator == "pattern" and "description" in best.schema:
            message = f"{best.instance!r} is not allowed: {best.schema['description']}"
        problems.add(field, message)


def exists(path: Path, display: str, field: str = "", shown: str | None = None) -> bool:
    """Whether ``path`` exists; any other failure to look it up is a :class:`ManifestError`."""
    try:
        path.stat()
    except FileNotFoundError:
        return False
    except OSError as exc:
        shown = shown if shown is not None else path.name
        raise ManifestError(display, field, f"{shown!r} cannot be looked up: {os_reason(exc)}") from None
    return True


def os_reason(exc: BaseException) -> str:
    """An OS error's reason without the path (messages name the path as the user knows it)."""
    return getattr(exc, "strerror", None) or str(exc)
