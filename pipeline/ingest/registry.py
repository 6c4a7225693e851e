"""Find the reader for a DAQ file by its suffix (ObsPy/xarray style registry).

Each reader module offers ``SUFFIXES``, ``is_<fmt>(path) -> bool`` (a cheap sniff of the
content), ``read(path, spec) -> RawLog`` and ``read_header(path, spec) -> LogHeader`` (what the
file says of its channels and time base without parsing its samples, for ``pipeline check``);
this module is the only place that knows them all. What a reader is given and states is in
:mod:`pipeline.ingest.log_spec`.
"""
from __future__ import annotations

from pathlib import Path
from types import ModuleType

from pipeline.errors import InputError
from pipeline.ingest import delimited, lvm, tdms
from pipeline.ingest.log_spec import LogHeader, LogSpec
from pipeline.run import RawLog

#: The readers, in the order their suffixes are tried.
READERS: tuple[ModuleType, ...] = (tdms, lvm, delimited)


def reader_for(path: Path, spec: LogSpec | None = None) -> ModuleType:
    """The reader module for ``path``, chosen by suffix."""
    suffix = path.suffix.lower()
    for module in READERS:
        if suffix in module.SUFFIXES:
            return module
    known = sorted(s for m in READERS for s in m.SUFFIXES)
    field = f"{spec.field}.file" if spec else ""
    raise InputError(path, field, f"unknown log format {suffix!r}; known suffixes: {known}")


def read_log(path: Path, spec: LogSpec | None = None) -> RawLog:
    """Read a DAQ log with the reader its suffix names."""
    spec = spec or LogSpec(file=path.name)
    if not path.is_file():
        raise InputError(path, f"{spec.field}.file", "file not found")
    return reader_for(path, spec).read(path, spec)


def read_log_header(path: Path, spec: LogSpec | None = None) -> LogHeader:
    """The header of a DAQ log, read by the reader its suffix names: the same parsing and
    checks as :func:`read_log` up to the samples, which are not parsed."""
    spec = spec or LogSpec(file=path.name)
    if not path.is_file():
        raise InputError(path, f"{spec.field}.file", "file not found")
    return reader_for(path, spec).read_header(path, spec)
