"""The campaign's calibration registry: ``calibrations.toml`` beside ``campaign.toml``.

A transducer is recalibrated now and then, so its gain belongs to the sensor (its serial number)
and to a span of dates, not to each run. A ``[[sensors]]`` entry may give ``serial`` instead of
``gain``/``offset``: when the manifest is loaded (:func:`resolve_serials`), the registry entry of
that serial valid on the run's ``date`` fills in gain, offset, unit (and ``gain_rel_u`` when the
entry gives one), and ``calibration`` records which entry it was (serial, validity, certificate,
the file's sha256). Calibration then applies the gain as for any sensor
(:func:`pipeline.ingest.calibrate.sensor_gain`), and the record goes into the channel's ``meta``.

Validity (README, input contract, Calibrations):

* ``valid_from`` and ``valid_to`` are both inclusive; a date without a time stands for its whole
  day, so one entry may end on 2026-03-09 and the next begin on 2026-03-10. Without
  ``valid_to`` an entry is open-ended.
* Two times are compared as instants when both state an offset (``Z``, ``+01:00``); otherwise on
  the wall clock as written, so a date in calibrations.toml is matched with the date the run.toml
  states, whatever its offset.
* A run dated by day alone (``date = 2026-03-09``) must lie wholly inside one entry: an entry that
  begins or ends within that day leaves the run's calibration undecided.
* Entries of one serial may not overlap: each instant has at most one calibration.

The resolved gain is part of the merged manifest, hence of the ingest fingerprint: editing an
entry re-ingests the runs that use it, and only those. The file's sha256 is kept out of the
fingerprint (:func:`fingerprint_view`), or adding a serial would re-ingest every run; a skipped
run's record keeps the hash of the file it was ingested with.
"""
from __future__ import annotations

import copy
import datetime as dt
import functools
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.errors import ManifestError
from pipeline.run import SENSOR_UNITS
from pipeline.toml_files import (
    Problems,
    exists,
    json_values,
    load_toml,
    os_reason,
    schema_problems,
    value_problems,
)

CALIBRATIONS_FILE = "calibrations.toml"
CALIBRATIONS_SCHEMA = "flume-calibrations-1"
#: key of a resolved sensor entry that records its calibration
RECORD_KEY = "calibration"
#: key of the record that the ingest fingerprint leaves out (module docstring)
SHA256_KEY = "file_sha256"

When = dt.date | dt.datetime


def parse_when(text: str) -> When:
    """A date or date-time as :func:`pipeline.toml_files.json_values` writes it (ISO 8601).

    Raises
    ------
    ValueError
        Neither a date nor a date-time (a TOML local time, free text).
    """
    if len(text) == 10:
        return dt.date.fromisoformat(text)
    value = dt.datetime.fromisoformat(text)  # 3.11 takes "Z" and a space for "T"
    if len(text) < 16:  # fromisoformat also takes "2026-03-09T10", which no TOML writer means
        raise ValueError(text)
    return value


def _start(value: When) -> dt.datetime:
    """The first instant a bound (or a run date) stands for."""
    return value if isinstance(value, dt.datetime) else dt.datetime.combine(value, dt.time.min)


def _end(value: When) -> dt.datetime:
    """The last instant a bound (or a run date) stands for: a date's is the end of its day."""
    return value if isinstance(value, dt.datetime) else dt.datetime.combine(value, dt.time.max)


def _aware(value: dt.datetime) -> bool:
    return value.tzinfo is not None and value.utcoffset() is not None


def _le(a: dt.datetime, b: dt.datetime) -> bool:
    """``a <= b``: as instants when both state an offset, else on the wall clock as written."""
    if not (_aware(a) and _aware(b)):
        a, b = a.replace(tzinfo=None), b.replace(tzinfo=None)
    return a <= b


def _text(value: When) -> str:
    return value.isoformat()


@dataclass(frozen=True)
class Calibration:
    """One entry of calibrations.toml."""

    index: int  # position in the file, for messages
    serial: str
    gain: float
    offset: float
    unit: str
    valid_from: When
    valid_to: When | None
    certificate: str
    gain_rel_u: float | None = None

    @property
    def field(self) -> str:
        return f"calibrations[{self.index}]"

    def span(self) -> str:
        start = _text(self.valid_from)
        return f"{start} onwards" if self.valid_to is None else f"{start} to {_text(self.valid_to)}"

    def describe(self) -> str:
        """How messages name the entry:
        ``calibrations[2] (2026-01-12 to 2026-03-09, certificate 'C-17')``."""
        return f"{self.field} ({self.span()}, certificate {self.certificate!r})"

    def covers(self, when: When) -> bool:
        """Whether the whole of ``when`` (a date: its day) lies in the entry's validity."""
        return _le(_start(self.valid_from), _start(when)) and (
            self.valid_to is None or _le(_end(when), _end(self.valid_to)))

    def meets(self, when: When) -> bool:
        """Whether any part of ``when`` lies in the entry's validity."""
        return _le(_start(self.valid_from), _end(when)) and (
            self.valid_to is None or _le(_start(when), _end(self.valid_to)))

    def overlaps(self, other: Calibration) -> bool:
        return (other.valid_to is None or _le(_start(self.valid_from), _end(other.valid_to))) and (
            self.valid_to is None or _le(_start(other.valid_from), _end(self.valid_to)))

    def record(self, sha256: str) -> dict[str, Any]:
        """What a run keeps of the entry it used (JSON values)."""
        return {
            "serial": self.serial,
            "valid_from": _text(self.valid_from),
            "valid_to": None if self.valid_to is None else _text(self.valid_to),
            "certificate": self.certificate,
            "file": CALIBRATIONS_FILE,
            SHA256_KEY: sha256,
        }


@dataclass(frozen=True)
class Registry:
    """A campaign's validated calibrations.toml."""

    entries: tuple[Calibration, ...]
    sha256: str  # of the file's bytes

    def of(self, serial: str) -> list[Calibration]:
        """The entries of one serial, in order of validity (they do not overlap)."""
        return sorted((c for c in self.entries if c.serial == serial), key=functools.cmp_to_key(
            lambda a, b: -1 if _le(_start(a.valid_from), _start(b.valid_from)) else 1))

    def pick(self, serial: str, when: When) -> Calibration | None:
        """The entry of ``serial`` valid on ``when``, or None."""
        return next((c for c in self.of(serial) if c.covers(when)), None)

    def why_none(self, serial: str, when: When) -> str:
        """Why :meth:`pick` found nothing, with the entries nearest ``when``."""
        entries = self.of(serial)
        if not entries:
            serials = sorted({c.serial for c in self.entries})
            shown = ", ".join(repr(s) for s in serials[:12]) + (", ..." if serials[12:] else "")
            return f"serial {serial!r} is not in {CALIBRATIONS_FILE} (its serials: {shown})"
        message = (f"no calibration of serial {serial!r} in {CALIBRATIONS_FILE} is valid on the "
                   f"run's date {_text(when)}")
        straddling = [c for c in entries if c.meets(when)]
        if straddling:  # only a run dated by day alone can meet an entry it is not inside
            return (f"{message}: {straddling[0].describe()} begins or ends within that day; "
                    f"give the run's date with its time of day")
        before = sum(_le(_start(c.valid_from), _start(when)) for c in entries)
        nearest = entries[max(0, before - 1): before + 1]
        return f"{message}; nearest: {'; '.join(c.describe() for c in nearest)}"


def load_calibrations(campaign_dir: Path) -> Registry | None:
    """The campaign's validated ``calibrations.toml``; None when it has none.

    Raises
    ------
    ManifestError
        Naming calibrations.toml, the field (``calibrations[2].valid_to``) and what was expected;
        every problem of the file in one message.
    """
    path = Path(campaign_dir) / CALIBRATIONS_FILE
    if not exists(path, CALIBRATIONS_FILE):
        return None
    data, _ = load_toml(path, CALIBRATIONS_FILE)
    try:
        sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise ManifestError(CALIBRATIONS_FILE, "", f"cannot be read: {os_reason(exc)}") from None
    data = json_values(data)
    problems = Problems(CALIBRATIONS_FILE)
    value_problems(data, problems)
    schema_problems(data, CALIBRATIONS_SCHEMA, problems)
    problems.raise_if_any()  # the checks below assume the schema holds

    entries = []
    for i, item in enumerate(data["calibrations"]):
        bounds: dict[str, When | None] = {"valid_from": None, "valid_to": None}
        for key in bounds:
            if key in item:
                try:
                    bounds[key] = parse_when(item[key])
                except ValueError:
                    problems.add(f"calibrations[{i}].{key}", f"{item[key]!r} is not a TOML date "
                                 f"(2026-03-09) or date-time (2026-03-09T10:00:00Z)")
        if bounds["valid_from"] is None:
            continue
        entry = Calibration(
            index=i, serial=item["serial"], gain=float(item["gain"]),
            offset=float(item.get("offset", 0.0)), unit=item["unit"],
            valid_from=bounds["valid_from"], valid_to=bounds["valid_to"],
            certificate=item["certificate"], gain_rel_u=item.get("gain_rel_u"),
        )
        if entry.valid_to is not None and not _le(_start(entry.valid_from), _end(entry.valid_to)):
            problems.add(f"{entry.field}.valid_to",
                         f"{_text(entry.valid_to)} is before valid_from {_text(entry.valid_from)}")
            continue
        entries.append(entry)
    for j, later in enumerate(entries):
        for earlier in entries[:j]:
            if earlier.serial == later.serial and earlier.overlaps(later):
                problems.add(f"{later.field}.valid_from",
                             f"serial {later.serial!r}: {later.describe()} overlaps "
                             f"{earlier.describe()}; a sensor has one calibration at a time "
                             f"(valid_from and valid_to are inclusive, a date is its whole day)")
    problems.raise_if_any()
    return Registry(tuple(entries), sha256)


def resolve_serials(data: dict[str, Any], campaign_dir: Path, display: str) -> None:
    """Fill every ``[[sensors]]`` entry of a merged, validated manifest that names a ``serial``
    with the calibration valid on the run's date (in place; module docstring).

    Raises
    ------
    ManifestError
        Naming the run.toml (``display``) and the field: gain or offset given beside serial, no
        date, no entry valid on the date (with the nearest ones), a unit that disagrees; or
        naming calibrations.toml when that file is absent or invalid.
    """
    named = [(i, s) for i, s in enumerate(data["sensors"]) if "serial" in s]
    if not named:
        return  # calibrations.toml is read only by the runs that use it
    problems = Problems(display)
    for i, sensor in named:
        for key in ("gain", "offset"):
            if key in sensor:
                problems.add(f"sensors[{i}].{key}",
                             f"give serial (its {CALIBRATIONS_FILE} entry sets gain and offset) or "
                             f"gain/offset, not both (serial {sensor['serial']!r})")
    problems.raise_if_any()

    registry = load_calibrations(campaign_dir)
    if registry is None:
        i, sensor = named[0]
        raise ManifestError(display, f"sensors[{i}].serial", f"serial {sensor['serial']!r} names a "
                            f"calibration, but the campaign has no {CALIBRATIONS_FILE} (beside "
                            f"campaign.toml)")
    serials = ", ".join(f"sensors[{i}].serial {s['serial']!r}" for i, s in named)
    if "date" not in data:
        raise ManifestError(display, "date", f"required field is missing: the calibration of "
                            f"{serials} is chosen by the run's date")
    try:
        when = parse_when(data["date"])
    except ValueError:
        raise ManifestError(display, "date", f"{data['date']!r} is not a date or date-time, and "
                            f"the calibration of {serials} is chosen by it") from None

    for i, sensor in named:
        field = f"sensors[{i}]"
        entry = registry.pick(sensor["serial"], when)
        if entry is None:
            problems.add(f"{field}.serial", registry.why_none(sensor["serial"], when))
            continue
        where = f"{CALIBRATIONS_FILE} {entry.describe()}"
        units = SENSOR_UNITS[sensor["kind"]]
        if entry.unit not in units:
            problems.add(f"{field}.serial", f"its calibration, {where}, is in {entry.unit!r}, "
                         f"not a unit of a {sensor['kind']} sensor ({', '.join(units)})")
        if "unit" in sensor and sensor["unit"] != entry.unit:
            problems.add(f"{field}.unit", f"{sensor['unit']!r} differs from the unit "
                         f"{entry.unit!r} of the sensor's calibration, {where}")
        given_u = sensor.get("gain_rel_u")
        if entry.gain_rel_u is not None and given_u is not None and given_u != entry.gain_rel_u:
            problems.add(f"{field}.gain_rel_u", f"{given_u!r} differs from the gain_rel_u "
                         f"{entry.gain_rel_u!r} of the sensor's calibration, {where}")
        sensor.update(gain=entry.gain, offset=entry.offset, unit=entry.unit)
        if entry.gain_rel_u is not None:
            sensor["gain_rel_u"] = entry.gain_rel_u
        sensor[RECORD_KEY] = entry.record(registry.sha256)
    problems.raise_if_any()


def fingerprint_view(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` without the calibrations file's sha256 in the sensors' records (module docstring:
    an edit of another entry must not re-ingest the run)."""
    if not any(RECORD_KEY in s for s in data.get("sensors", []) or []):
        return data
    view = copy.deepcopy(data)
    for sensor in view["sensors"]:
        sensor.get(RECORD_KEY, {}).pop(SHA256_KEY, None)
    return view
