"""A short seeded fuzz run of every target (tests/fuzz/harness.py): no crash, hang, memory
blow-up or invalid read; and the harness itself tells those outcomes apart."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzz import harness, mutators, targets
from fuzz.harness import Case
from fuzz.seeds import Seed, all_seeds
from pipeline.errors import InputError

#: Cases of the default run: a few hundred, a few seconds on two workers.
CASES = 400
SEED = 20260314


@pytest.fixture(scope="module")
def seeds(tmp_path_factory, request) -> list[Seed]:
    import os

    from conftest import EXTERNAL_DATA_ENV  # the same place the reader tests look

    override = os.environ.get(EXTERNAL_DATA_ENV)
    external = Path(override) if override else (
        Path(__file__).resolve().parents[2].parent / "shared" / "data" / "external")
    return all_seeds(tmp_path_factory.mktemp("fuzz") / "campaign",
                     external if external.is_dir() else None)


def test_seeds_cover_every_target_and_read_cleanly(seeds, tmp_path):
    assert {s.target for s in seeds} == set(targets.TARGETS)
    for k, seed in enumerate(seeds):
        if seed.name.startswith("real/dataset_summary"):
            continue  # the real summary table is refused, rightly (text in numeric columns)
        outcome = harness.run_case(seeds, Case(k, "crlf", 0), tmp_path) if (
            seed.target in ("lvm", "delimited")) else harness.run_case(
                seeds, Case(k, "truncate", 0), tmp_path)
        assert outcome[0] in ("ok", "input_error"), (seed.name, outcome)
        result = targets.TARGETS[seed.target](seed.data, _fresh(tmp_path, k), seed.options)
        assert result is not None, seed.name


def _fresh(tmp_path: Path, k: int) -> Path:
    folder = tmp_path / f"seed{k}"
    folder.mkdir()
    return folder


def test_a_short_seeded_run_has_no_failure(seeds):
    cases = harness.make_cases(seeds, CASES, SEED)
    report = harness.run(seeds, cases, workers=2)
    counts = report.counts
    assert sum(counts.values()) == CASES
    assert report.failed() == 0, report.table() + "\n" + "\n".join(
        f"{key}: {f.seed} {f.mutator} rng {f.rng_seed}: {f.message}"
        for key, f in report.failures.items())
    for name in targets.TARGETS:  # every target both reads and refuses some mutants
        assert counts[(name, "ok")] > 0 and counts[(name, "input_error")] > 0, report.table()


# --- the harness tells outcomes apart --------------------------------------------------------

def _probe(data: bytes, workdir: Path, options: dict):
    what = data.decode()
    if what == "input_error":
        raise InputError("probe", "field", "refused")
    if what == "invalid":
        raise targets.Invalid("a read that breaks an invariant")
    if what == "crash":
        return {}["missing"]
    if what == "memory":
        return np.ones(1 << 40)  # 8 TiB, over the worker's limit
    if what == "spin":
        while True:
            pass
    if what == "block":
        import time
        time.sleep(3600)
    if what == "die":
        import os
        import signal
        os.kill(os.getpid(), signal.SIGSEGV)
    return "read"


def test_the_harness_classifies_every_outcome(monkeypatch):
    monkeypatch.setitem(targets.TARGETS, "probe", _probe)
    monkeypatch.setitem(mutators.FOR_TARGET, "probe", [mutators.identity])
    kinds = ["ok", "input_error", "invalid", "crash", "memory", "spin", "block", "die"]
    probe_seeds = [Seed("probe", kind, kind.encode()) for kind in kinds]
    cases = [Case(k, "identity", 0) for k in range(len(kinds))]
    report = harness.run(probe_seeds, cases, workers=2, time_limit_s=1, wall_limit_s=5.0,
                         warm_up=False)
    assert dict(report.counts) == {("probe", "ok"): 1, ("probe", "input_error"): 1,
                                   ("probe", "invalid"): 1, ("probe", "crash"): 2,
                                   ("probe", "memory"): 1, ("probe", "hang"): 2}
    sites = {f.outcome: f.site for f in report.failures.values() if f.outcome != "crash"}
    assert sites["memory"].startswith("MemoryError")
    hangs = sorted(f.site for f in report.failures.values() if f.outcome == "hang")
    # the spinning probe meets the CPU limit, unless a loaded machine lets the wall limit
    # come first; the blocked one uses no CPU and meets the wall limit
    assert hangs[-1] == "over 5 s of wall time"
    assert hangs[0] in ("over 1 s of CPU", "over 5 s of wall time")
    crashes = sorted(f.site for f in report.failures.values() if f.outcome == "crash")
    assert crashes[0].startswith("KeyError at test_fuzz.py")
    assert crashes[1] == "worker died (exit code -11)"
