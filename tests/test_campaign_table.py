"""`pipeline campaign from-table` / `campaign table`: the round trip on the example campaign
(.csv and .xlsx), a lab's hand-made test log, and every refusal leaving nothing written."""
from __future__ import annotations

import csv
import datetime as dt
import os
import shutil
import tomllib
from pathlib import Path

import openpyxl
import pytest

from pipeline.cli import main
from pipeline.manifest import load_campaign_defaults, load_run_manifest
from pipeline.synthetic.campaign import write_example_campaign

# the example's variety: TDMS/LVM/CSV/text logs with their options, a load cell in place of a
# pressure sensor, a folder of frames, a check dam, the other slope and solid fraction
RUNS = ["I20-C04-b12", "I20-C04-b20", "I20-C04-b30", "I20-C04-b36", "I20-C04-chk", "I25-C06-b50"]


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("example") / "campaign"
    write_example_campaign(folder, runs=RUNS)
    return folder


def merged(campaign: Path) -> dict[str, dict]:
    defaults = load_campaign_defaults(campaign)
    return {d.name: load_run_manifest(d, campaign, defaults).data
            for d in sorted(campaign.iterdir()) if d.is_dir()}


@pytest.mark.parametrize("suffix", [".csv", ".xlsx"])
def test_round_trip_example(example, tmp_path, suffix, capsys):
    table, template, out = tmp_path / f"runs{suffix}", tmp_path / "template.toml", tmp_path / "new"
    assert main(["campaign", "table", str(example), "--out", str(table), "--template", str(template)]) == 0
    assert main(["campaign", "from-table", str(table), "--out", str(out), "--template", str(template)]) == 0
    assert f"wrote {len(RUNS)} runs to {out}" in capsys.readouterr().out
    # the table carries every field that differs between runs: the merged manifests are equal
    assert merged(out) == merged(example)
    for run in RUNS:  # raw files hard-linked (same file system here)
        for name in ("daq", "basal"):
            source = next((example / run).glob(f"{name}.*"))
            assert os.stat(source).st_ino == os.stat(out / run / source.name).st_ino
    frames = example / "I20-C04-b30" / "frames"
    assert sorted(p.name for p in frames.iterdir()) == sorted(p.name for p in (out / "I20-C04-b30" / "frames").iterdir())


def test_copy_and_stdout(example, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["campaign", "table", str(example), "--template", "template.toml"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith("run_id,date,notes,inclination_deg")
    (tmp_path / "runs.csv").write_text(text, encoding="utf-8")  # paths relative to the cwd
    assert main(["campaign", "from-table", "runs.csv", "--out", "copied", "--template",
                 "template.toml", "--files", "copy"]) == 0
    assert merged(tmp_path / "copied") == merged(example)
    source, copy = example / "I20-C04-b12" / "daq.lvm", tmp_path / "copied" / "I20-C04-b12" / "daq.lvm"
    assert os.stat(source).st_ino != os.stat(copy).st_ino and source.read_bytes() == copy.read_bytes()


# --- a lab's own test log --------------------------------------------------------------------


@pytest.fixture
def lab(example, tmp_path) -> Path:
    """raw/T01, raw/T02 with one example run's files; template.toml from that run's set-up."""
    run = example / "I20-C04-b12"
    for test in ("T01", "T02"):
        folder = tmp_path / "raw" / test
        folder.mkdir(parents=True)
        for name in ("daq.lvm", "basal.csv", "side.avi"):
            shutil.copy(run / name, folder / name)
    assert main(["campaign", "table", str(example), "--out", str(tmp_path / "unused.csv"),
                 "--template", str(tmp_path / "template.toml")]) == 0
    return tmp_path


def write_csv(path: Path, rows: list[list]) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows(rows)
    return path


def write_xlsx(path: Path, rows: list[list]) -> Path:
    book = openpyxl.Workbook()
    for row in rows:
        book.active.append(row)
    book.save(path)
    return path


HEADER = ["run_id", "date", "inclination_deg", "solid_fraction", "barrier_type", "slit_width_m",
          "n_slits", "notes", "folder", "sensors.P1.gain"]


def test_lab_table_xlsx(lab, tmp_path):
    rows = [HEADER,
            ["T01", dt.datetime(2026, 5, 4, 9, 30), 22.5, 0.5, "slit", 0.03, 2.0, "first", "raw/T01", 9.5],
            ["T02", dt.date(2026, 5, 5), 18, None, "check", None, None, None, "raw/T02", None],
            [None] * len(HEADER)]  # a formatted but empty row below the data
    table = write_xlsx(tmp_path / "log.xlsx", rows)
    book = openpyxl.load_workbook(table)
    book.active["B3"].number_format = "yyyy-mm-dd"  # an Excel date cell
    book.save(table)
    out = tmp_path / "new"
    assert main(["campaign", "from-table", str(table), "--out", str(out), "--template",
                 str(lab / "template.toml")]) == 0
    runs = merged(out)
    t1, t2 = runs["T01"], runs["T02"]
    assert t1["date"] == "2026-05-04T09:30:00" and t2["date"] == "2026-05-05"
    assert t1["flume"] == {"inclination_deg": 22.5, "width_m": 0.2}
    assert t1["barrier"]["n_slits"] == 2 and isinstance(t1["barrier"]["n_slits"], int)
    assert t1["sensors"][0]["gain"] == 9.5 and t2["sensors"][0]["gain"] == 9.938974  # the template's
    assert t2["material"]["solid_fraction"] == 0.4  # empty cell: the template's value
    assert t2["barrier"] == {"type": "check", "x_m": 2.5, "height_m": 0.3}  # no slit left over
    assert t1["notes"] == "first" and "notes" not in t2  # the template carries no per-run notes
    assert "2026-05-05" in (out / "T02" / "run.toml").read_text().replace(" ", "")


def test_lab_table_csv_file_columns(lab, tmp_path):
    rows = [["run_id", "date", "log_daq", "log_basal", "video", "flume.inclination_deg", "video.fps"],
            ["T01", "2026-05-04T09:30:00+02:00", "raw/T01/daq.lvm", "raw/T01/basal.csv",
             str(tmp_path / "raw" / "T01" / "side.avi"), "25", "250"]]
    out = tmp_path / "new"
    assert main(["campaign", "from-table", str(write_csv(tmp_path / "log.csv", rows)), "--out",
                 str(out), "--template", str(lab / "template.toml")]) == 0
    t1 = merged(out)["T01"]
    assert t1["date"] == "2026-05-04T09:30:00+02:00"
    assert t1["flume"]["inclination_deg"] == 25.0 and t1["video"]["fps"] == 250.0
    assert sorted(p.name for p in (out / "T01").iterdir()) == ["basal.csv", "daq.lvm", "run.toml", "side.avi"]


# --- refusals: named, no traceback, nothing written --------------------------------------------


def refused(lab, tmp_path, capsys, rows, code=1, xlsx=False) -> str:
    table = (write_xlsx if xlsx else write_csv)(tmp_path / ("log.xlsx" if xlsx else "log.csv"), rows)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["campaign", "from-table", str(table), "--out", str(tmp_path / "new"),
                 "--template", str(lab / "template.toml")]) == code
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no CAMPAIGN, no staging folder
    err = capsys.readouterr().err
    assert "Traceback" not in err and str(table) in err
    return err


def row(run_id="T01", **cells):
    base = {"run_id": run_id, "folder": "raw/T01"}
    return base | cells


def rows_of(*dicts):
    header = list(dict.fromkeys(k for d in dicts for k in d))
    return [header] + [[d.get(k, "") for k in header] for d in dicts]


def test_unknown_column(lab, tmp_path, capsys):
    err = refused(lab, tmp_path, capsys, rows_of(row(inclination=20)))
    assert "column 'inclination': unknown column" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(**{"barrier.colour": "red"})))
    assert "column 'barrier.colour': unknown column" in err


def test_bad_header(lab, tmp_path, capsys):
    err = refused(lab, tmp_path, capsys, [["run_id", "folder", "run_id"], ["T01", "raw/T01", "T01"]])
    assert "column 'run_id': appears twice in the header" in err
    err = refused(lab, tmp_path, capsys, [["run_id", "folder", "slit_width_m", "barrier.slit_width_m"],
                                          ["T01", "raw/T01", "0.03", "0.03"]])
    assert "column 'barrier.slit_width_m': sets barrier.slit_width_m, as column 'slit_width_m' does" in err
    err = refused(lab, tmp_path, capsys, [["run_id", "folder", ""], ["T01", "raw/T01", "5"]])
    assert "row 2: column 3 has a value but no name in the header" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(sensors="P1 P9")))
    assert "row 2, column 'sensors': 'P9' is neither in the template's sensors" in err


def test_duplicate_run_id(lab, tmp_path, capsys):
    err = refused(lab, tmp_path, capsys, rows_of(row(), row(folder="raw/T02")))
    assert "row 3, column 'run_id': run id 'T01' is also in row 2" in err


@pytest.mark.parametrize("xlsx", [False, True])
def test_bad_values_name_row_and_column(lab, tmp_path, capsys, xlsx):
    err = refused(lab, tmp_path, capsys, rows_of(row(), row("T02", folder="raw/T02", solid_fraction=1.5)), xlsx=xlsx)
    assert "row 3, column 'solid_fraction': material.solid_fraction: 1.5 must be at most 1" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(inclination_deg="steep")), xlsx=xlsx)
    assert "row 2, column 'inclination_deg': 'steep' is not a number" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(n_slits=2.5)), xlsx=xlsx)
    assert "row 2, column 'n_slits': " in err and "2.5" in err and "is not a whole number" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(**{"sensors.P1.unit": "psi"})), xlsx=xlsx)
    assert "row 2, column 'sensors.P1.unit': sensors[0].unit:" in err
    # a [video] problem too: ingest would drop the video, a new campaign refuses it
    err = refused(lab, tmp_path, capsys, rows_of(row(fps=0.5)), xlsx=xlsx)
    assert "row 2, column 'fps': video.fps: 0.5 must be at least 1" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(**{"video.markers": "[1"})), xlsx=xlsx)
    assert "row 2, column 'video.markers': '[1' is neither an inline TOML nor a JSON value" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(date="14/03/2026")), xlsx=xlsx)
    assert "row 2, column 'date': '14/03/2026' is not an ISO date" in err
    err = refused(lab, tmp_path, capsys, rows_of(row("bad/id")), xlsx=xlsx)
    assert "row 2, column 'run_id': 'bad/id' is not a run id" in err


def test_missing_raw_file(lab, tmp_path, capsys):
    (tmp_path / "raw" / "T02" / "basal.csv").unlink()
    err = refused(lab, tmp_path, capsys, rows_of(row(), row("T02", folder="raw/T02")))
    assert "row 3, column 'folder': file 'basal.csv' not found" in err
    err = refused(lab, tmp_path, capsys, rows_of(row(log_daq="raw/T01/daq.tdms")))
    assert "row 2, column 'log_daq': file 'raw/T01/daq.tdms' not found" in err
    err = refused(lab, tmp_path, capsys, rows_of({"run_id": "T01"}))
    assert "row 2 (run T01): no file for log 'daq': give it in a log_daq column" in err


def test_existing_campaign_not_overwritten(lab, tmp_path, capsys):
    out = tmp_path / "new"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    table = write_csv(tmp_path / "log.csv", rows_of(row()))
    assert main(["campaign", "from-table", str(table), "--out", str(out), "--template",
                 str(lab / "template.toml")]) == 2
    assert "exists and is not an empty folder" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"] and (out / "keep.txt").read_text() == "mine"


def test_usage_errors(lab, tmp_path, capsys):
    assert main(["campaign", "from-table", str(tmp_path / "log.xls"), "--out", str(tmp_path / "x")]) == 2
    assert main(["campaign", "from-table", str(tmp_path / "absent.csv"), "--out", str(tmp_path / "x")]) == 2
    assert main(["campaign", "table", str(lab), "--out", str(tmp_path / "t.txt")]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_logs_and_video_left_out(lab, tmp_path):
    """A row's logs column leaves a log out (its sensors go along); video 'none' drops [video]."""
    rows = rows_of(row(logs="daq", video="none"))
    out = tmp_path / "new"
    assert main(["campaign", "from-table", str(write_csv(tmp_path / "log.csv", rows)), "--out",
                 str(out), "--template", str(lab / "template.toml")]) == 0
    t1 = merged(out)["T01"]
    assert [log["name"] for log in t1["logs"]] == ["daq"] and "video" not in t1
    assert {s["log"] for s in t1["sensors"]} == {"daq"}
    assert sorted(p.name for p in (out / "T01").iterdir()) == ["daq.lvm", "run.toml"]


def test_campaign_toml_as_template(example, lab, tmp_path):
    """campaign.toml serves as a template too (here with the run's set-up from the table)."""
    rows = rows_of(row(log_daq="raw/T01/daq.lvm", log_basal="raw/T01/basal.csv", video="none",
                       inclination_deg=20, solid_fraction=0.4, barrier_type="check"))
    rows = [[h for h in rows[0] if h != "folder"], [v for h, v in zip(rows[0], rows[1], strict=True) if h != "folder"]]
    template = tmp_path / "campaign.toml"
    shutil.copy(example / "campaign.toml", template)
    with template.open("a") as f:  # the example's own campaign.toml has no sensors: add two
        f.write('\n[[sensors]]\nname = "P1"\nkind = "barrier_pressure"\nlog = "daq"\nchannel = "P1"\n'
                'unit = "kPa"\nheight_m = 0.015\n\n[[sensors]]\nname = "N1"\nkind = "basal_normal"\n'
                'log = "basal"\nchannel = "N1"\nunit = "Pa"\nx_m = 2.3\n')
    out = tmp_path / "new"
    assert main(["campaign", "from-table", str(write_csv(tmp_path / "log.csv", rows)), "--out",
                 str(out), "--template", str(template)]) == 0
    t1 = merged(out)["T01"]
    assert t1["flume"] == {"width_m": 0.2, "inclination_deg": 20.0} and len(t1["sensors"]) == 2


def test_table_refusals(example, tmp_path, capsys):
    assert main(["campaign", "table", str(example), "--out", str(example / "t.csv")]) == 2
    assert "outside the campaign folder" in capsys.readouterr().err
    assert not (example / "t.csv").exists()
    broken = tmp_path / "broken"
    shutil.copytree(example, broken)
    toml = broken / "I20-C04-b12" / "run.toml"
    toml.write_text(toml.read_text().replace("solid_fraction = 0.4", "solid_fraction = 4.0"))
    assert main(["campaign", "table", str(broken), "--out", str(tmp_path / "t.csv")]) == 1
    err = capsys.readouterr().err
    assert "I20-C04-b12/run.toml: material.solid_fraction: 4.0 must be at most 1" in err
    assert not (tmp_path / "t.csv").exists()


def test_campaign_file_copied_and_validated(example, tmp_path, capsys):
    table, template = tmp_path / "runs.csv", tmp_path / "template.toml"
    assert main(["campaign", "table", str(example), "--out", str(table), "--template", str(template)]) == 0
    out = tmp_path / "new"
    assert main(["campaign", "from-table", str(table), "--out", str(out), "--template", str(template),
                 "--campaign-file", str(example / "campaign.toml")]) == 0
    assert (out / "campaign.toml").read_text() == (example / "campaign.toml").read_text()
    assert merged(out) == merged(example)
    bad = tmp_path / "campaign.toml"
    bad.write_text('schema = "flume-campaign/1"\n[flume]\nwidth_m = -1.0\n')
    assert main(["campaign", "from-table", str(table), "--out", str(tmp_path / "new2"), "--template",
                 str(template), "--campaign-file", str(bad)]) == 1
    assert f"{bad}: flume.width_m: -1.0 must be greater than 0" in capsys.readouterr().err
    assert not (tmp_path / "new2").exists()


def test_serials_with_calibrations_file(lab, tmp_path):
    """A sensor's serial column stays a serial; the calibrations file goes to the new campaign."""
    calibrations = tmp_path / "calibrations.toml"
    calibrations.write_text('schema = "flume-calibrations/1"\n\n[[calibrations]]\nserial = "PT-1"\n'
                            'gain = 9.9\noffset = -4.9\nunit = "kPa"\nvalid_from = 2026-01-01\n'
                            'certificate = "C-1"\n')
    template = tmp_path / "template.toml"
    text = template.read_text().replace('gain = 9.938974\noffset = -4.969487\nunit = "kPa"\n', "")
    template.write_text(text)
    rows = rows_of(row(date="2026-05-04", **{"sensors.P1.serial": "PT-1"}))
    out = tmp_path / "new"
    assert main(["campaign", "from-table", str(write_csv(tmp_path / "log.csv", rows)), "--out",
                 str(out), "--template", str(template), "--campaign-file", str(calibrations)]) == 0
    p1 = merged(out)["T01"]["sensors"][0]
    assert p1["serial"] == "PT-1" and p1["gain"] == 9.9
    assert "gain" not in (out / "T01" / "run.toml").read_text().split('name = "P2"')[0]
    again = tmp_path / "again.toml"  # the table's template keeps the serial, not its gain
    assert main(["campaign", "table", str(out), "--out", str(tmp_path / "again.csv"), "--template", str(again)]) == 0
    p1 = tomllib.loads(again.read_text())["sensors"][0]
    assert p1["serial"] == "PT-1" and "gain" not in p1


def test_table_notes_what_would_not_come_back(example, tmp_path, capsys):
    changed = tmp_path / "changed"
    shutil.copytree(example, changed)
    toml = changed / "I20-C04-b12" / "run.toml"  # the first run: the template's
    toml.write_text(toml.read_text().replace("solid_fraction = 0.4", "solid_fraction = 0.4\nbulk_density_kg_m3 = 1990.0"))
    assert main(["campaign", "table", str(changed), "--out", str(tmp_path / "t.csv")]) == 0
    err = capsys.readouterr().err
    assert "note: I20-C04-b20: material.bulk_density_kg_m3 absent would come back as 1990.0" in err
    assert err.count("note:") == len(RUNS) - 1


def test_interrupted_leaves_nothing(example, tmp_path, monkeypatch, capsys):
    import pipeline.campaign_table_runs as runs

    table, template = tmp_path / "runs.csv", tmp_path / "template.toml"
    assert main(["campaign", "table", str(example), "--out", str(table), "--template", str(template)]) == 0
    placed = []
    real = runs._place

    def place_then_interrupt(source, target, mode):
        if len(placed) == 5:
            raise KeyboardInterrupt
        placed.append(target)
        real(source, target, mode)

    monkeypatch.setattr(runs, "_place", place_then_interrupt)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["campaign", "from-table", str(table), "--out", str(tmp_path / "new"), "--template", str(template)]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no CAMPAIGN, no hidden staging folder


@pytest.mark.parametrize(("argv", "words"), [
    (["campaign"], ["from-table", "table"]),
    (["campaign", "from-table"], ["TABLE", "--out", "--template", "--files", "--campaign-file", "log_<name>"]),
    (["campaign", "table"], ["CAMPAIGN", "--out", "--template", "stdout"]),
])
def test_help(capsys, argv, words):
    with pytest.raises(SystemExit) as info:
        main([*argv, "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    assert all(word in text for word in words), text


def test_rows_are_numbered_as_the_sheet_shows(lab, tmp_path, capsys):
    rows = [[None], [None]] + rows_of(row(solid_fraction=-1))  # blank rows above the header
    err = refused(lab, tmp_path, capsys, rows, xlsx=True)
    assert "row 4, column 'solid_fraction': material.solid_fraction: -1.0 must be at least 0" in err
