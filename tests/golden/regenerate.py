"""Rewrite tests/golden/example_results.csv from the current pipeline.

    .venv/bin/python tests/golden/regenerate.py

Run it only when a change of the reduced values is intended (see test_golden.py), and commit
the table with the change that explains it; it prints what changed.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/ (as pytest's pythonpath)

from golden.table import GOLDEN_CSV, differences, read_golden, reduce_example, write_golden  # noqa: E402


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="golden-") as work:
        fresh = reduce_example(Path(work))
    changes = differences(fresh, read_golden()) if GOLDEN_CSV.exists() else ["(no golden table yet)"]
    write_golden(fresh)
    print(f"{GOLDEN_CSV}: {len(fresh)} runs written; {len(changes)} value(s) changed")
    for line in changes:
        print(f"  {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
