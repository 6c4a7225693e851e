"""Files written whole or not at all: a hidden temporary beside the target, renamed over it.

:func:`os.replace` is atomic on POSIX, so a reader (or a later run after a crash or kill)
sees either the earlier file or the new one, never half of one. Temporaries are named
``.<name>.tmp-<pid>``, which :func:`pipeline.store.remove_stale_temporaries` recognises and
removes once their writer is gone.
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

#: Marks a temporary file; the writer's pid follows it.
TMP_MARK = ".tmp-"


def temporary_for(target: Path) -> Path:
    """The hidden temporary of ``target`` for this process."""
    target = Path(target)
    return target.with_name(f".{target.name}{TMP_MARK}{os.getpid()}")


@contextlib.contextmanager
def replacing(target: Path) -> Iterator[Path]:
    """Yield a temporary path to write (the target's folder made if needed); on success it
    replaces ``target``, on error it is removed."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_for(target)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes(target: Path, data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically; returns ``target``."""
    with replacing(target) as tmp:
        tmp.write_bytes(data)
    return Path(target)


def write_text(target: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically; returns ``target``."""
    return write_bytes(target, text.encode("utf-8"))
