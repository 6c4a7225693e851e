"""OUT/logs: one tab-separated line per event, a file per UTC day, append-only."""
from __future__ import annotations

import subprocess
import sys
from datetime import UTC, datetime

from pipeline.day_log import RunLog, log_files, log_path
from pipeline.stages import RunOutcome


def test_lines_are_tab_separated_and_timestamped(tmp_path):
    log = RunLog(tmp_path, invocation="inv-1")
    log.event("run", "-", "start", "campaign c\tout o\nnext")
    log.outcome("ingest", RunOutcome("R1", "done", "3 logs", 1.234))
    path = log_path(tmp_path)
    assert path == tmp_path / "logs" / f"pipeline-run-{datetime.now(UTC):%Y-%m-%d}.log"
    lines = path.read_text().splitlines()
    assert len(lines) == 2
    fields = [line.split("\t") for line in lines]
    assert all(len(f) == 7 for f in fields)
    assert fields[0][1:6] == ["inv-1", "run", "-", "start", ""] and fields[0][6] == "campaign c out o next"
    assert fields[1][2:] == ["ingest", "R1", "done", "1.23", "3 logs"]
    assert datetime.fromisoformat(fields[1][0].replace("Z", "+00:00")).tzinfo is not None


def test_earlier_lines_are_kept_and_writers_do_not_interleave(tmp_path):
    RunLog(tmp_path, "old").event("run", "-", "summary", "earlier")
    code = ("import sys; from pipeline.day_log import RunLog; log = RunLog(sys.argv[1], sys.argv[2]); "
            "[log.event('ingest', f'R{i}', 'done', 'x' * 300) for i in range(200)]")
    procs = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path), f"w{k}"]) for k in range(3)]
    for proc in procs:
        assert proc.wait() == 0
    lines = log_path(tmp_path).read_text().splitlines()
    assert lines[0].endswith("earlier") and len(lines) == 601
    assert all(line.count("\t") == 6 and line.endswith("x" * 300) for line in lines[1:])
    assert log_files(tmp_path) == [log_path(tmp_path)]
