"""Helpers of the fault tests (tests/test_faults.py) and their benchmark: the campaign, commands
run as a user the file permissions apply to, random kills and the comparison of two OUTs."""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
from factory import write_csv_run

from pipeline.store import read_reduced
from pipeline.synthetic.campaign import campaign_run_ids, write_example_campaign

#: the stages a kill is drawn over
STAGES = ("ingest", "reduce", "report", "run")

#: Run in a child before the CLI: a root process gives up the capabilities that let it ignore
#: file permissions (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH; linux/capability.h), so chmod
#: binds it as it binds any user, while it keeps reading what it owns (the interpreter).
_UNPRIVILEGED = """
import ctypes, os, sys
if os.geteuid() == 0:
    libc = ctypes.CDLL(None, use_errno=True)
    class Header(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]
    class Data(ctypes.Structure):
        _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32),
                    ("inheritable", ctypes.c_uint32)]
    header, data = Header(0x20080522, 0), (Data * 2)()  # _LINUX_CAPABILITY_VERSION_3
    if libc.capget(ctypes.byref(header), data) != 0:
        sys.exit("capget failed")
    mask = ~((1 << 1) | (1 << 2)) & 0xFFFFFFFF
    data[0].effective &= mask; data[0].permitted &= mask; data[0].inheritable &= mask
    if libc.capset(ctypes.byref(header), data) != 0:
        sys.exit("capset failed")
if sys.argv[1:2] == ["--can-read"]:  # a probe: exit 0 when the file can still be read
    try:
        open(sys.argv[2], "rb").close()
    except PermissionError:
        sys.exit(13)
    sys.exit(0)
from pipeline.cli import main
sys.exit(main(sys.argv[1:]))
"""


def write_fault_campaign(path: Path, text_runs: int = 1) -> list[str]:
    """One example run with video and small delimited-text runs whose v and h are given in
    [reduce] (so every stage has work for each run); returns the run ids."""
    video_run = campaign_run_ids()[0]
    write_example_campaign(path, runs=[video_run])
    ids = [video_run]
    for i in range(text_runs):
        run_dir = write_csv_run(path, f"T{i}", seed=i + 1)
        (run_dir / "run.toml").write_text((run_dir / "run.toml").read_text()
                                          + "\n[reduce]\nvelocity_m_s = 2.5\ndepth_m = 0.05\n")
        ids.append(f"T{i}")
    return sorted(ids)


def command(stage: str, campaign: Path, out: Path, *extra: str) -> list[str]:
    """The CLI command of a stage on ``campaign`` / ``out``."""
    where = [str(campaign), "--out", str(out)] if stage in ("ingest", "run") else [str(out)]
    return [sys.executable, "-m", "pipeline.cli", stage, *where, *extra]


def unprivileged(argv: list[str]) -> list[str]:
    """``pipeline ARGV`` in a process that file permissions bind even when it runs as root."""
    return [sys.executable, "-c", _UNPRIVILEGED, *argv]


def timed(cmd: list[str], timeout: float = 900) -> tuple[subprocess.CompletedProcess, float]:
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return done, time.perf_counter() - start


def kill_after(cmd: list[str], delay_s: float) -> bool:
    """Start ``cmd`` and SIGKILL it after ``delay_s``; True if it was still running then."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc.wait(timeout=delay_s)
        return False
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return True


def temporaries(out: Path) -> list[str]:
    """Hidden temporaries (``.name.tmp-<pid>``) anywhere in OUT."""
    return sorted(str(p.relative_to(out)) for p in Path(out).rglob(".*") if ".tmp-" in p.name)


def copy_out(source: Path, target: Path) -> Path:
    shutil.copytree(source, target, symlinks=True)
    return target


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def run_file_digest(path: Path) -> dict:
    """What a run file must hold for two OUTs to be the same: fingerprints, channel data,
    and the reduced values (not the times they were written)."""
    with h5py.File(path, "r") as h5:  # opens: the file is complete
        digest = {"input_fingerprint": h5.attrs["input_fingerprint"],
                  "channels": {name: np.asarray(g["values"]).tobytes() for name, g in h5["channels"].items()},
                  "reduce_fingerprint": h5["reduced"].attrs["reduce_fingerprint"] if "reduced" in h5 else None}
    reduced = read_reduced(path)
    digest["reduced"] = None if reduced is None else {k: v for k, v in reduced.items() if not k.endswith("_utc")}
    return digest


def differences(out: Path, reference: Path, reduced: bool = True) -> list[str]:
    """How OUT differs from an uninterrupted run's (empty when it is the same); ``reduced=False``
    compares what ingest writes only."""
    found = []
    names = sorted(p.name for p in (out / "runs").glob("*.h5"))
    expected = sorted(p.name for p in (reference / "runs").glob("*.h5"))
    if names != expected:
        return [f"run files {names} != {expected}"]
    for name in names:
        ours, theirs = run_file_digest(out / "runs" / name), run_file_digest(reference / "runs" / name)
        if not reduced:
            for digest in (ours, theirs):
                digest.pop("reduce_fingerprint"), digest.pop("reduced")
        if not _same(ours, theirs):
            found.append(f"runs/{name} differs")
    if reduced:
        if not (out / "results.csv").exists():
            found.append("results.csv missing")
        elif (out / "results.csv").read_bytes() != (reference / "results.csv").read_bytes():
            found.append("results.csv differs")
    found += [f"temporary left: {name}" for name in temporaries(out)]
    return found


def report_problems(out: Path) -> list[str]:
    """What is wrong with OUT/report (missing, half-written)."""
    html, pdf = out / "report" / "index.html", out / "report" / "report.pdf"
    problems = [f"{p.name} missing" for p in (html, pdf) if not p.is_file()]
    if html.is_file() and not html.read_text(encoding="utf-8").rstrip().endswith("</html>"):
        problems.append("index.html incomplete")
    if pdf.is_file():
        data = pdf.read_bytes()
        if not (data.startswith(b"%PDF") and b"%%EOF" in data[-64:]):
            problems.append("report.pdf incomplete")
    return problems


def stage_windows(reference: Path, wall_s: float) -> dict[str, float]:
    """How long each stage's command runs, from an uninterrupted ``pipeline run``'s day log and
    wall time: the process start (imports, the lock) plus the stage's own seconds."""
    seconds = {}
    for path in sorted((reference / "logs").glob("*.log")):
        for line in path.read_text().splitlines():
            fields = line.split("\t")
            stage, subject, status, value = fields[2], fields[3], fields[4], fields[5]
            if subject == "-" and status in ("summary", "built") and value:
                seconds[stage] = float(value)
    start = max(wall_s - seconds["run"], 0.0)
    return {"ingest": start + seconds["ingest"], "reduce": start + seconds["reduce"],
            "report": start + seconds["report"], "run": wall_s}


def kill_trial(stage: str, campaign: Path, reference: Path, out: Path, delay_s: float) -> dict:
    """SIGKILL a stage's command after ``delay_s``, run it again, and compare OUT with the
    uninterrupted run's. ingest and run start from an empty OUT; reduce (``--force``) and report
    from a copy of the reference, so a kill lands while earlier outputs exist. After a killed
    report, ``pipeline run`` is the rerun (it finds the report current and removes what the
    killed build left)."""
    if stage in ("reduce", "report"):
        copy_out(reference, out)
    killed = kill_after(command(stage, campaign, out, *(["--force"] if stage == "reduce" else [])), delay_s)
    left = temporaries(out) if out.exists() else []
    problems = [f"after the kill: {p}" for p in report_problems(out)] if stage == "report" else []
    rerun = subprocess.run(command("run" if stage == "report" else stage, campaign, out),
                           capture_output=True, text=True, timeout=900)
    if rerun.returncode != 0:
        problems.append(f"rerun exit {rerun.returncode}: {rerun.stderr[-400:]}")
    problems += differences(out, reference, reduced=stage != "ingest")
    if stage in ("report", "run"):
        problems += report_problems(out)
    return {"stage": stage, "delay_s": delay_s, "killed": killed, "temporaries_at_kill": len(left),
            "problems": problems}
