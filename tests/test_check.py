"""``pipeline check``: a dry run of ingest that names every problem of a run and writes nothing.

The example campaign (three runs: every log format, a video file and a frame folder) is written
once; each broken case changes a copy, and checks that the run fails naming the file and the
field while the folder's tree and mtimes stay as they were.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from pipeline import check as check_module
from pipeline.check import check_campaign
from pipeline.cli import main
from pipeline.errors import InputError
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log, read_log_header
from pipeline.manifest import load_run_manifest
from pipeline.synthetic.campaign import write_example_campaign

# daq.lvm + basal.csv + side.avi; daq.txt + basal.tdms + side.avi; daq.tdms + basal.lvm + frames/
B12, B20, B30 = RUNS = ["I20-C04-b12", "I20-C04-b20", "I20-C04-b30"]


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    """The example campaign's three runs (read-only: copy it before changing it)."""
    path = tmp_path_factory.mktemp("check") / "campaign"
    write_example_campaign(path, runs=RUNS)
    return path


@pytest.fixture
def campaign(example, tmp_path) -> Path:
    """A private copy of the example, free to break."""
    path = tmp_path / "campaign"
    shutil.copytree(example, path)
    return path


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """Every entry under ``root`` with its size and mtime: what "nothing written" compares."""
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in root.rglob("*")}


def _check(capsys, campaign: Path, *runs: str) -> tuple[int, str]:
    """``pipeline check`` on ``runs``; asserts it wrote nothing in or beside the campaign."""
    before, beside = _tree(campaign), sorted(campaign.parent.iterdir())
    code = main(["check", str(campaign), *(["--runs", *runs] if runs else [])])
    captured = capsys.readouterr()
    assert _tree(campaign) == before
    assert sorted(campaign.parent.iterdir()) == beside  # no OUT, no log, no traceback file
    assert "Traceback" not in captured.out + captured.err
    return code, captured.out


def test_the_example_is_ok(capsys, example):
    code, out = _check(capsys, example)
    assert code == 0
    assert out.splitlines() == [f"{run}: ok" for run in RUNS] + ["check: 3 ok, 0 with problems"]


def _edit(path: Path, old: str, new: str, count: int = 1) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text, (path, old)
    path.write_text(text.replace(old, new, count), encoding="utf-8")


def _set_heights(path: Path, heights: list[str]) -> None:
    values = iter(heights)
    text = re.sub(r"height_m = \S+", lambda _: f"height_m = {next(values)}", path.read_text())
    path.write_text(text)


def _collinear(path: Path) -> None:
    """Every marker on the bed line z = 0: no homography."""
    text = path.read_text()
    path.write_text(re.sub(r"xz_m = \[([\d.]+), [\d.]+\]", r"xz_m = [\1, 0.0]", text))


def _overwrite(path: Path, offset: int, data: bytes) -> None:
    raw = bytearray(path.read_bytes())
    raw[offset:offset + len(data)] = data
    path.write_bytes(bytes(raw))


def _cut(path: Path, fraction: float) -> None:
    raw = path.read_bytes()
    path.write_bytes(raw[:int(len(raw) * fraction)])


def _heights(run: str, *heights: str):
    return lambda c: _set_heights(c / run / "run.toml", list(heights))


def _rename(run: str, file: str, old: str, new: str):
    return lambda c: _edit(c / run / file, old, new)


M12, M20, M30 = (f"{run}/run.toml" for run in RUNS)
#: case: (run, how it is broken, the problem line that must be printed)
CASES = {
    "log deleted": (
        B12, lambda c: (c / B12 / "basal.csv").unlink(),
        f"{M12}: logs[1].file: 'basal.csv' not found in the run folder"),
    "LVM channel renamed": (
        B12, _rename(B12, "daq.lvm", "X_Value\tP1\t", "X_Value\tPX\t"),
        f"{M12}: sensors[0].channel: 'P1' is not a channel of daq.lvm"),
    "CSV channel renamed": (
        B12, _rename(B12, "basal.csv", "time,N1,", "time,NN1,"),
        f"{M12}: sensors[5].channel: 'N1' is not a channel of basal.csv"),
    "trigger channel renamed": (
        B12, _rename(B12, "basal.csv", ",TRIG\n", ",SYNC\n"),
        f"{M12}: sensors[7].channel: 'TRIG' is not a channel of basal.csv"),
    "delimited time column renamed": (
        B12, _rename(B12, "basal.csv", "time,", "t,"),
        f"{B12}/basal.csv: logs[1].time_column: no column named 'time'"),
    "video missing": (
        B20, lambda c: (c / B20 / "side.avi").unlink(),
        f"{B20}/side.avi: video.file: no such video file or frame folder"),
    "fps = 0": (
        B20, _rename(B20, "run.toml", "fps = 200.0", "fps = 0.0"),
        f"{M20}: video.fps: "),
    "heights reversed": (
        B20, _heights(B20, "0.105", "0.075", "0.045", "0.015"),
        f"{M20}: sensors[1].height_m: 0.075 m is below sensors[0]"),
    "height repeated": (
        B20, _heights(B20, "0.015", "0.045", "0.045", "0.105"),
        f"{M20}: sensors[2].height_m: 0.045 m is also the height of sensors[1]"),
    "height above the barrier": (
        B20, _heights(B20, "0.015", "0.045", "0.075", "0.35"),
        f"{M20}: sensors[3].height_m: 0.35 m is not on the barrier face"),
    "mask vertex outside the frame": (
        B20, _rename(B20, "run.toml", "depth_station_x_m = 2.3",
                     "depth_station_x_m = 2.3\nmask = [{ px = [[0, 0], [40, 0], [40, 9999]] }]"),
        f"{M20}: video.mask[0].px"),
    "markers collinear": (
        B30, lambda c: _collinear(c / B30 / "run.toml"),
        f"{M30}: video.markers: the markers' xz_m are (nearly) collinear"),
    "TDMS corrupt": (
        B30, lambda c: _overwrite(c / B30 / "daq.tdms", 30, b"\xff" * 170),
        f"{B30}/daq.tdms: not a readable TDMS file"),
    "TDMS not TDMS": (
        B30, lambda c: (c / B30 / "daq.tdms").write_bytes(b"PK\x03\x04 a zip file"),
        f"{B30}/daq.tdms: not a readable TDMS file: it starts with b'PK\\x03\\x04'"),
    "TDMS cut short": (
        B20, lambda c: _cut(c / B20 / "basal.tdms", 0.6),
        f"{B20}/basal.tdms: file is truncated"),
    "LVM cut short": (
        B30, lambda c: _cut(c / B30 / "basal.lvm", 0.5),
        f"{B30}/basal.lvm: file is truncated"),
    "frame folder too short": (
        B30, lambda c: [p.unlink() for p in sorted((c / B30 / "frames").iterdir())[10:]],
        f"{B30}/frames: video.file: only 10 frames; at least 15 are needed"),
    "frame folder empty": (
        B30, lambda c: [p.unlink() for p in (c / B30 / "frames").iterdir()],
        f"{B30}/frames: video.file: folder holds no numbered frames"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_broken_run_is_named_with_its_file_and_field(capsys, campaign, case):
    run, breaks, expected = CASES[case]
    breaks(campaign)
    other = next(r for r in RUNS if r != run)
    code, out = _check(capsys, campaign, run, other)
    assert code == 1
    assert f"{other}: ok" in out  # the other run is checked all the same
    assert re.search(rf"^{run}: \d+ problems?$", out, re.M), out
    assert f"\n  {expected}" in out, out
    summary = out.splitlines()[-1]
    assert re.fullmatch(r"check: 1 ok, 1 with problems \(\d+ problems?\)", summary), out


def test_every_problem_of_a_run_is_listed(capsys, campaign):
    CASES["log deleted"][1](campaign)
    CASES["LVM channel renamed"][1](campaign)
    _set_heights(campaign / B12 / "run.toml", ["0.015", "0.045", "0.075", "0.5"])
    (campaign / B12 / "side.avi").unlink()
    code, out = _check(capsys, campaign, B12)
    assert code == 1
    lines = out.splitlines()
    assert lines[0] == f"{B12}: 4 problems"
    assert [line.split(": ")[1] for line in lines[1:5]] == [
        "logs[1].file", "sensors[0].channel", "sensors[3].height_m", "video.file"]
    assert lines[-1] == "check: 0 ok, 1 with problems (4 problems)"


def test_a_tdms_log_cut_short_is_ok_when_allowed(capsys, campaign):
    CASES["TDMS cut short"][1](campaign)
    _edit(campaign / B20 / "run.toml", 'file = "basal.tdms"',
          'file = "basal.tdms"\nallow_truncated = true')
    code, out = _check(capsys, campaign, B20)
    assert (code, out.splitlines()[0]) == (0, f"{B20}: ok"), out


def test_a_bad_campaign_toml_fails_every_run(capsys, campaign):
    _edit(campaign / "campaign.toml", 'schema = "flume-campaign/1"', 'schema = "flume-campaign/9"')
    code, out = _check(capsys, campaign)
    assert code == 1
    assert out.count("campaign.toml: schema: ") == len(RUNS), out


def test_a_defect_is_an_internal_error_of_its_run_alone(capsys, campaign, monkeypatch):
    real = check_module._check_heights

    def defect(manifest, result):
        if manifest.run_id == B20:
            raise ZeroDivisionError("a defect")
        real(manifest, result)

    monkeypatch.setattr(check_module, "_check_heights", defect)
    code, out = _check(capsys, campaign)
    assert code == 1
    assert f"{B12}: ok" in out and f"{B30}: ok" in out
    assert f"{B20}: 1 problem\n  internal error: ZeroDivisionError: a defect\n" in out


def test_unknown_runs_fail_and_usage_errors_exit_2(capsys, example, tmp_path):
    code, out = _check(capsys, example, "R99", B12)
    assert code == 1 and "R99: 1 problem\n  no run folder 'R99'" in out and f"{B12}: ok" in out
    assert main(["check", str(example / B12)]) == 2  # a run folder given as CAMPAIGN
    assert "is a run folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["check", str(tmp_path / "empty")]) == 2
    assert "holds no run folders" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:  # argparse: not a folder
        main(["check", str(tmp_path / "absent")])
    assert info.value.code == 2


def test_header_reads_agree_with_the_readers(example):
    """Each log's header read names the channels the full read gives, with its time base."""
    for run in RUNS:
        manifest = load_run_manifest(example / run, example)
        for i, entry in enumerate(manifest.logs):
            spec = LogSpec.from_manifest(entry, i)
            path = manifest.run_dir / spec.file
            header, log = read_log_header(path, spec), read_log(path, spec)
            assert set(header.channels) == set(log.channels), path
            for name, channel in header.channels.items():
                raw = log.channels[name]
                t = raw.times(len(raw.values))
                assert channel.dt_s == pytest.approx(t[1] - t[0], rel=1e-9), (path, name)
                assert channel.duration_s == pytest.approx(t[-1] - t[0], rel=1e-9), (path, name)


def test_check_library_returns_the_problems(example):
    results = check_campaign(example, only=[B12])
    assert [(r.run_id, r.ok, r.problems) for r in results] == [(B12, True, [])]
    assert results[0].seconds > 0


def _mutations(raw: bytes):
    """Cut, emptied, garbled and line-mangled versions of a file's bytes."""
    for fraction in (0.0, 0.001, 0.01, 0.3, 0.77, 0.999):
        yield f"cut at {fraction}", raw[:int(len(raw) * fraction)]
    for offset in (0, 16, 100, 1000, len(raw) // 2):
        yield f"garbled at {offset}", raw[:offset] + b"\xff\x00\x13" * 40 + raw[offset + 120:]
    yield "CR line ends", raw.replace(b"\n", b"\r")
    yield "blank tail", raw + b"\n" * 5000


@pytest.mark.parametrize("run", RUNS)
def test_header_reads_of_damaged_logs_fail_cleanly_or_agree_with_the_readers(example, tmp_path, run):
    """Whatever a log's bytes, its header read gives an InputError or the readers' channels."""
    manifest = load_run_manifest(example / run, example)
    for i, entry in enumerate(manifest.logs):
        spec = LogSpec.from_manifest(entry, i)
        raw = (manifest.run_dir / spec.file).read_bytes()
        for label, data in _mutations(raw):
            path = tmp_path / spec.file
            path.write_bytes(data)
            try:
                header = read_log_header(path, spec)
            except InputError:
                continue
            try:
                log = read_log(path, spec)
            except InputError:
                continue  # the header looked fine; only the samples tell (docs/check.md)
            assert set(header.channels) == set(log.channels), (spec.file, label)


def test_header_reads_of_real_files_agree_with_the_readers(external_data):
    """Real TDMS and LVM files (npTDMS', lvm_read's): the header read fails where the reader
    fails, on the same field, or names the same channels with the same time base."""
    paths = sorted([*(external_data / "tdms").glob("*.tdms"), *(external_data / "lvm").glob("*.lvm")])
    assert paths
    for path in paths:
        spec = LogSpec(file=path.name)
        try:
            log = read_log(path, spec)
        except InputError as exc:
            with pytest.raises(InputError) as info:
                read_log_header(path, spec)
            assert info.value.field == exc.field, path
            continue
        header = read_log_header(path, spec)
        assert set(header.channels) == set(log.channels), path
        for name, channel in header.channels.items():
            raw = log.channels[name]
            t = raw.times(len(raw.values))
            if len(t) > 1:
                assert channel.dt_s == pytest.approx(t[1] - t[0], rel=1e-9), (path, name)
                assert channel.duration_s == pytest.approx(t[-1] - t[0], rel=1e-9), (path, name)
