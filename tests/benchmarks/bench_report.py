"""Benchmark of ``pipeline report``: cold, one-new-run and no-change builds, output sizes, and the
same builds by an earlier version of the code in the same run (the baseline).

Usage::

    python tests/benchmarks/bench_report.py [--runs N] [--example-runs RUN_ID ...]
                                            [--baseline REV] [--skip-pipeline-run]

Campaigns: the bundled example (ingested and reduced, videos read for key frames) and a synthetic
campaign of N run files without video plus a results.csv. For each: a cold build (no
``OUT/report``), a build with nothing changed, and a build after one new run was added (the
example: after one run's notes changed and it was ingested and reduced again). With
``--baseline REV`` (e.g. a commit before the figure cache) the cold build is repeated by that
version, checked out with ``git worktree`` and run in a subprocess on a copy of the same OUT.
Unless ``--skip-pipeline-run``, ``pipeline run`` on the example is timed cold and after one run's
manifest changed (the scheduled job's case; fresh processes, imports included).
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the report test helpers

from report.support import make_example, write_results, write_synthetic_runs  # noqa: E402

from pipeline.cli.common import quiet_third_parties  # noqa: E402
from pipeline.report import build_report  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
_BASELINE = """
import sys, time
from pathlib import Path
from pipeline.report import build_report
start = time.perf_counter()
result = build_report(Path(sys.argv[1]), campaign_dir=Path(sys.argv[2]) if sys.argv[2] else None)
print(time.perf_counter() - start, result.html_bytes, result.pdf_pages)
"""


def _build(out: Path, campaign: Path | None = None):
    start = time.perf_counter()
    result = build_report(out, campaign_dir=campaign)
    return time.perf_counter() - start, result


def _line(label: str, seconds: float, result) -> str:
    pdf = result.pdf_path.stat().st_size / 1e6
    return (f"  {label:22s} {seconds:7.2f} s   figures drawn {result.figures_drawn:4d}, cached "
            f"{result.figures_cached:4d}; HTML {result.html_bytes / 1e6:5.2f} MB, PDF {pdf:5.2f} MB, "
            f"{result.pdf_pages} pages{' (unchanged)' if result.unchanged else ''}\n"
            f"  {'':22s} steps: " + ", ".join(f"{k} {v:.2f} s" for k, v in result.seconds.items()))


def _baseline(rev: str, worktree: Path, out: Path, campaign: Path | None) -> str:
    copy = out.parent / f"{out.name}-baseline"
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(out, copy, ignore=shutil.ignore_patterns("report"))
    done = subprocess.run([sys.executable, "-c", _BASELINE, str(copy), str(campaign or "")], cwd=worktree,
                          env={"PYTHONPATH": str(worktree), "PATH": "/usr/bin:/bin"}, capture_output=True, text=True)
    if done.returncode != 0:
        return f"  baseline {rev}: failed ({done.stderr.strip().splitlines()[-1:]})"
    seconds, html_bytes, pages = done.stdout.split()[-3:]
    return f"  {'cold, ' + rev:22s} {float(seconds):7.2f} s   HTML {int(html_bytes) / 1e6:5.2f} MB, {pages} pages"


def _example(args, tmp: Path, worktree: Path | None) -> None:
    from pipeline.ingest.campaign import ingest_campaign
    from pipeline.reduce.stage import reduce_campaign
    from pipeline.synthetic.campaign import campaign_run_ids

    runs = args.example_runs or campaign_run_ids()
    campaign, out = make_example(tmp / "example", runs=runs, script_run=runs[0], broken=False)
    print(f"example campaign, {len(runs)} runs with video (key frames read):")
    cold, result = _build(out, campaign)
    print(_line("cold", cold, result))
    print(_line("nothing changed", *_build(out, campaign)))
    toml = campaign / runs[-1] / "run.toml"
    toml.write_text(re.sub(r"^notes = .*$", 'notes = "re-read after calibration"', toml.read_text(), count=1,
                           flags=re.M))
    ingest_campaign(campaign, out, only=[runs[-1]], force=True)
    reduce_campaign(out, only=[runs[-1]])
    print(_line("one run changed", *_build(out, campaign)))
    if worktree is not None:
        print(_baseline(args.baseline, worktree, out, campaign))


def _synthetic(args, tmp: Path, worktree: Path | None) -> None:
    out = tmp / "synthetic" / "out"
    ids = write_synthetic_runs(out, args.runs)
    write_results(out, ids)
    print(f"synthetic campaign, {args.runs} runs without video:")
    cold, result = _build(out)
    print(_line("cold", cold, result))
    print(_line("nothing changed", *_build(out)))
    ids += write_synthetic_runs(out, 1, start=args.runs)
    write_results(out, ids)
    print(_line("one new run", *_build(out)))
    if worktree is not None:
        print(_baseline(args.baseline, worktree, out, None))


def _pipeline_run(tmp: Path) -> None:
    from pipeline.synthetic.campaign import campaign_run_ids, write_example_campaign

    campaign, out = tmp / "run" / "campaign", tmp / "run" / "out"
    write_example_campaign(campaign)
    cmd = [sys.executable, "-m", "pipeline.cli", "run", str(campaign), "--out", str(out)]

    def timed() -> tuple[float, int]:
        start = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        return time.perf_counter() - start, done.returncode

    cold, code = timed()
    toml = campaign / campaign_run_ids()[0] / "run.toml"
    print("pipeline run on the example (fresh processes, imports included):")
    print(f"  cold {cold:.1f} s (exit {code})")
    edits = (("its notes changed", lambda text: re.sub(r"^notes = .*$", 'notes = "changed"', text, count=1,
                                                        flags=re.M)),
             ("a sensor's gain changed", lambda text: re.sub(r"^gain = ([0-9.]+)$",
                                                             lambda m: f"gain = {float(m.group(1)) * 1.01:.6f}",
                                                             text, count=1, flags=re.M)))
    for label, edit in edits:
        toml.write_text(edit(toml.read_text()))
        warm, code = timed()
        print(f"  one run's manifest changed, {label}: {warm:.1f} s (exit {code}), {warm / cold:.2f} of cold")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100, help="runs of the synthetic campaign (default 100)")
    parser.add_argument("--example-runs", nargs="*", default=None, help="runs of the example (default: all 12)")
    parser.add_argument("--baseline", default=None, metavar="REV", help="also time the cold builds of REV")
    parser.add_argument("--skip-pipeline-run", action="store_true", help="do not time `pipeline run`")
    args = parser.parse_args()
    quiet_third_parties()  # OpenCV's per-video notes, as the CLI keeps them off the terminal
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        worktree = None
        if args.baseline:
            worktree = tmp / "baseline"
            subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(worktree), args.baseline],
                           check=True, capture_output=True)
        try:
            _example(args, tmp, worktree)
            _synthetic(args, tmp, worktree)
            if not args.skip_pipeline_run:
                _pipeline_run(tmp)
        finally:
            if worktree is not None:
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(worktree)],
                               capture_output=True)


if __name__ == "__main__":
    main()
