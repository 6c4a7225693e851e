"""Manifest loading, merging and validation: every error names the file and the field."""
import os

import pytest
from factory import write_csv_run

from pipeline.errors import ManifestError
from pipeline.manifest import load_campaign_defaults, load_run_manifest, merge_defaults


def _edit(run_dir, old, new):
    path = run_dir / "run.toml"
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def _error(campaign, run_id="R1") -> ManifestError:
    with pytest.raises(ManifestError) as info:
        load_run_manifest(campaign / run_id, campaign)
    return info.value


def test_valid_manifest_loads_with_iso_date(tmp_path):
    write_csv_run(tmp_path, "R1")
    m = load_run_manifest(tmp_path / "R1", tmp_path)
    assert m.run_id == "R1"
    assert m.data["date"] == "2026-03-14T10:22:00+00:00"
    assert m.sensors[1]["unit"] == "Pa" and m.logs[0]["time_column"] == "time"
    assert m.resolve("daq.csv", "logs[0].file") == (tmp_path / "R1" / "daq.csv").resolve()
    assert 'run_id = "R1"' in m.text


def test_campaign_defaults_merge_under_run_and_run_wins(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    _edit(run, "[flume]\ninclination_deg = 20.0\nwidth_m = 0.20\n", "[flume]\ninclination_deg = 25.0\n")
    (tmp_path / "campaign.toml").write_text(
        'schema = "flume-campaign/1"\n[campaign]\nname = "C"\n[flume]\ninclination_deg = 10.0\nwidth_m = 0.3\n'
        '[material]\nbulk_density_kg_m3 = 1990.0\n'
    )
    m = load_run_manifest(run, tmp_path)
    assert m.data["flume"] == {"inclination_deg": 25.0, "width_m": 0.3}
    assert m.data["material"]["bulk_density_kg_m3"] == 1990.0
    assert m.data["material"]["solid_fraction"] == 0.6
    assert "campaign" not in m.data and m.data["schema"] == "flume-run/1"
    assert m.text.startswith("# --- campaign.toml ---")


def test_merge_replaces_arrays_whole():
    merged = merge_defaults({"a": {"x": 1, "y": 2}, "l": [1, 2]}, {"a": {"y": 3}, "l": [9]})
    assert merged == {"a": {"x": 1, "y": 3}, "l": [9]}


@pytest.mark.parametrize(
    ("old", "new", "field", "words"),
    [
        ('kind = "barrier_pressure"', 'kind = "barrier_stress"', "sensors[1].kind", "barrier_pressure"),
        ('unit = "Pa"', 'unit = "N"', "sensors[1].unit", "'N' is not one of ['Pa', 'kPa']"),
        ('unit = "Pa"', 'unit = "psi"', "sensors[1].unit", "psi"),
        ('file = "daq.csv"', 'file = "../other/daq.csv"', "logs[0].file", "'..'"),
        ('file = "daq.csv"', 'file = "/data/daq.csv"', "logs[0].file", "absolute"),
        ('file = "daq.csv"', 'file = "C:\\\\lab\\\\daq.csv"', "logs[0].file", "absolute"),
        ('run_id = "R1"', 'run_id = "R2"', "run_id", "folder"),
        ('log = "daq"\nchannel = "P1"', 'log = "basal"\nchannel = "P1"', "sensors[1].log", "not a [[logs]] name"),
        ("width_m = 0.20\n", "", "flume.width_m", "required"),
        ("gain = 1000.0", "gian = 1000.0", "sensors[1].gian", "unknown field"),
        ('time_column = "time"', "sample_rate_hz = -1000.0", "logs[0].sample_rate_hz", "-1000.0 must be greater than 0"),
        ("slit_width_m = 0.036\nn_slits = 1", "slit_width_m = 0.15\nn_slits = 2", "barrier.slit_width_m", "B < 1"),
        ('type = "slit"', 'type = "check"', "barrier.slit_width_m", "no slit"),
        ("height_m = 0.015\n", "", "sensors[1].height_m", "required"),
    ],
)
def test_invalid_manifest_names_file_and_field(tmp_path, old, new, field, words):
    _edit(write_csv_run(tmp_path, "R1"), old, new)
    error = _error(tmp_path)
    assert error.file == "R1/run.toml"
    assert error.field == field
    assert words in error.message
    assert str(error).startswith(f"R1/run.toml: {field}: ")


def test_several_problems_are_all_listed(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    _edit(run, 'unit = "Pa"', 'unit = "psi"')
    _edit(run, 'kind = "trigger"', 'kind = "trig"')
    message = str(_error(tmp_path))
    assert "sensors[0].kind" in message and "sensors[1].unit" in message


def test_symlink_out_of_campaign_is_refused(tmp_path):
    campaign = tmp_path / "campaign"
    run = write_csv_run(campaign, "R1")
    outside = tmp_path / "elsewhere.csv"
    outside.write_text("time,TRIG,P1\n")
    (run / "link.csv").symlink_to(outside)
    _edit(run, 'file = "daq.csv"', 'file = "link.csv"')
    error = _error(campaign)
    assert error.field == "logs[0].file" and "outside the campaign" in error.message


def test_toml_syntax_error_gives_line(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    _edit(run, "inclination_deg = 20.0", "inclination_deg = = 20.0")
    error = _error(tmp_path)
    assert error.file == "R1/run.toml" and "line 7" in error.message


def test_run_folder_without_run_toml(tmp_path):
    (tmp_path / "R9").mkdir()
    error = _error(tmp_path, "R9")
    assert error.file == "R9/run.toml" and "no run.toml" in error.message


def test_one_trigger_per_log(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    _edit(run, 'kind = "barrier_pressure"', 'kind = "trigger"')
    _edit(run, 'unit = "Pa"\nheight_m = 0.015', 'unit = "V"')
    error = _error(tmp_path)
    assert error.field == "sensors[1].kind" and "one per log" in error.message


def test_invalid_campaign_toml(tmp_path):
    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\nrun_id = "X"\n[flume]\nwidth_m = -1\n')
    with pytest.raises(ManifestError) as info:
        load_campaign_defaults(tmp_path)
    assert info.value.file == "campaign.toml"
    assert "flume.width_m" in str(info.value) and "run_id" in str(info.value)


VIDEO_TABLE = """
[video]
file = "side.avi"
fps = {fps}
depth_station_x_m = 2.0
markers = [
  {{ px = [0.0, 0.0], xz_m = [0.0, 0.0] }},
  {{ px = [10.0, 0.0], xz_m = [1.0, 0.0] }},
  {{ px = [10.0, 10.0], xz_m = [1.0, 1.0] }},
  {{ px = [0.0, 10.0], xz_m = [{marker_x}, 1.0] }},
]
"""


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("gain = 1000.0", "gain = nan", "sensors[1].gain"),
        ("offset = 0.0", "offset = -inf", "sensors[1].offset"),
        ("width_m = 0.20", "width_m = nan", "flume.width_m"),  # NaN passes exclusiveMinimum
        ("inclination_deg = 20.0", "inclination_deg = inf", "flume.inclination_deg"),
        ("d_max_m = 0.010", "d_max_m = +nan", "material.d_max_m"),
        ("x_m = 2.50", "x_m = inf", "barrier.x_m"),
        ('time_column = "time"', "sample_rate_hz = nan", "logs[0].sample_rate_hz"),
    ],
)
def test_non_finite_numbers_are_refused(tmp_path, old, new, field):
    _edit(write_csv_run(tmp_path, "R1"), old, new)
    error = _error(tmp_path)
    assert error.field == field and "is not a finite number" in error.message
    assert "; also" not in error.message  # reported once, not again by a schema bound


def test_non_finite_number_in_campaign_toml_and_nested_arrays(tmp_path):
    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\n[reduce]\nlowpass_hz = inf\n')
    with pytest.raises(ManifestError) as info:
        load_campaign_defaults(tmp_path)
    assert info.value.file == "campaign.toml" and info.value.field == "reduce.lowpass_hz"
    (tmp_path / "campaign.toml").unlink()
    run = write_csv_run(tmp_path, "R1")
    with (run / "run.toml").open("a") as f:
        f.write(VIDEO_TABLE.format(fps="200.0", marker_x="nan"))
    m = load_run_manifest(run, tmp_path)  # a bad [video] costs the video only
    assert "video.markers[3].xz_m[0]: nan is not a finite number" in m.video_error


@pytest.mark.parametrize(
    ("fps", "words"),
    [("nan", "nan is not a finite number"), ("inf", "inf is not a finite number"),
     ("1e-300", "1e-300 must be at least 1"), ("2e6", "2000000.0 must be at most 1000000"),
     ("0.0", "0.0 must be at least 1")],
)
def test_video_fps_outside_its_range_is_refused(tmp_path, fps, words):
    run = write_csv_run(tmp_path, "R1")
    with (run / "run.toml").open("a") as f:
        f.write(VIDEO_TABLE.format(fps=fps, marker_x="0.0"))
    m = load_run_manifest(run, tmp_path)
    assert m.video_error == f"R1/run.toml: video.fps: {words}" and "video" not in m.data


def test_video_fps_in_range_is_kept(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    with (run / "run.toml").open("a") as f:
        f.write(VIDEO_TABLE.format(fps="1.0", marker_x="0.0"))
    m = load_run_manifest(run, tmp_path)
    assert m.video_error == "" and m.data["video"]["fps"] == 1.0


@pytest.mark.parametrize(
    "name", [".", "..", "", "a/b", " P1", "P1 ", "P 1", "P1\\n", "P\\u0001", "P\\t1", "Pé", "P" * 101]
)
def test_names_unsafe_as_hdf5_names_are_refused(tmp_path, name):
    run = write_csv_run(tmp_path, "R1")
    _edit(run, 'name = "P1"', f'name = "{name}"')
    error = _error(tmp_path)
    assert error.field == "sensors[1].name", error
    _edit(run, f'name = "{name}"', 'name = "P1"')
    _edit(run, 'name = "daq"', f'name = "{name}"')
    _edit(run, 'log = "daq"', f'log = "{name}"')
    _edit(run, 'log = "daq"', f'log = "{name}"')
    error = _error(tmp_path)
    assert error.field == "logs[0].name", error


def test_names_with_dots_dashes_and_underscores_are_kept(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    _edit(run, 'name = "P1"', 'name = "P1.a-b_c"')
    assert load_run_manifest(run, tmp_path).sensors[1]["name"] == "P1.a-b_c"


@pytest.mark.parametrize("delimiter", ["é", "\\n", "\\r", "\\u0000", "a", "7", '\\"', ".", "-", "+", ";;"])
def test_delimiters_the_reader_cannot_use_are_refused(tmp_path, delimiter):
    _edit(write_csv_run(tmp_path, "R1"), 'time_column = "time"', f'time_column = "time"\ndelimiter = "{delimiter}"')
    error = _error(tmp_path)
    assert error.field == "logs[0].delimiter", error


@pytest.mark.parametrize(("delimiter", "decimal"), [(",", ",")])
def test_delimiter_equal_to_decimal_separator_is_refused(tmp_path, delimiter, decimal):
    _edit(write_csv_run(tmp_path, "R1"), 'time_column = "time"',
          f'time_column = "time"\ndelimiter = "{delimiter}"\ndecimal = "{decimal}"')
    error = _error(tmp_path)
    assert error.field == "logs[0].delimiter" and "decimal separator" in error.message


@pytest.mark.parametrize("delimiter", [",", ";", "\\t", " ", "|", ":", "'"])
def test_usable_delimiters_are_accepted(tmp_path, delimiter):
    _edit(write_csv_run(tmp_path, "R1"), 'time_column = "time"', f'time_column = "time"\ndelimiter = "{delimiter}"')
    assert len(load_run_manifest(tmp_path / "R1", tmp_path).logs[0]["delimiter"]) == 1


@pytest.mark.parametrize("decimal", [".", ","])
def test_schema_and_text_reader_take_the_same_delimiters(tmp_path, decimal):
    """Every ASCII character and a few others: the manifest accepts a delimiter exactly when
    the text reader can use it."""
    import json

    from pipeline.errors import InputError
    from pipeline.ingest.delimited import check_delimiter

    run = write_csv_run(tmp_path, "R1")
    template = (run / "run.toml").read_text()
    disagree = []
    for char in [chr(i) for i in range(128)] + ["é", "\u00a0", "\u2028", "；"]:
        options = f'time_column = "time"\ndelimiter = {json.dumps(char)}\ndecimal = "{decimal}"'
        (run / "run.toml").write_text(template.replace('time_column = "time"', options, 1))
        try:
            load_run_manifest(run, tmp_path)
            manifest_takes = True
        except ManifestError:
            manifest_takes = False
        try:
            check_delimiter(run / "daq.csv", "logs[0].delimiter", char, decimal)
            reader_takes = True
        except InputError:
            reader_takes = False
        if manifest_takes != reader_takes:
            disagree.append(char)
    assert disagree == []


def test_byte_order_mark_is_accepted(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    (run / "run.toml").write_bytes(b"\xef\xbb\xbf" + (run / "run.toml").read_bytes())
    (tmp_path / "campaign.toml").write_bytes(b"\xef\xbb\xbf" + b'schema = "flume-campaign/1"\n')
    m = load_run_manifest(run, tmp_path)
    assert m.run_id == "R1" and not m.text.startswith("\ufeff")


def test_file_name_too_long_names_the_field(tmp_path):
    _edit(write_csv_run(tmp_path, "R1"), 'file = "daq.csv"', f'file = "{"d" * 300}.csv"')
    error = _error(tmp_path)
    assert error.field == "logs[0].file" and "File name too long" in error.message


def test_run_toml_that_cannot_be_read_names_the_path(tmp_path):
    (tmp_path / "R1" / "run.toml").mkdir(parents=True)  # a folder where the file is meant
    error = _error(tmp_path)
    assert error.file == "R1/run.toml" and "cannot be read" in error.message


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file: no permission error to provoke")
def test_unreadable_run_toml_and_log_folder_name_the_path(tmp_path):
    run = write_csv_run(tmp_path, "R1")
    (run / "run.toml").chmod(0)
    try:
        error = _error(tmp_path)
        assert error.file == "R1/run.toml" and "Permission denied" in error.message
    finally:
        (run / "run.toml").chmod(0o644)
    (run / "data").mkdir()
    (run / "daq.csv").rename(run / "data" / "daq.csv")
    _edit(run, 'file = "daq.csv"', 'file = "data/daq.csv"')
    (run / "data").chmod(0)
    try:
        error = _error(tmp_path)
        assert error.field == "logs[0].file" and "Permission denied" in error.message
    finally:
        (run / "data").chmod(0o755)


def test_symlinked_run_folder_loads_under_its_own_name(tmp_path):
    campaign, share = tmp_path / "campaign", tmp_path / "share"
    campaign.mkdir()
    target = write_csv_run(share, "R1")
    target = target.rename(share / "2026-03-14 first test")  # the share's own folder name
    (campaign / "R1").symlink_to(target, target_is_directory=True)
    m = load_run_manifest(campaign / "R1", campaign)
    assert m.run_id == "R1" and m.display_path == "R1/run.toml"
    assert m.resolve("daq.csv", "logs[0].file") == (target / "daq.csv").resolve()
    # a symlink from inside the run folder to elsewhere is still refused
    (tmp_path / "elsewhere.csv").write_text("time,TRIG,P1\n")
    (target / "link.csv").symlink_to(tmp_path / "elsewhere.csv")
    _edit(target, 'file = "daq.csv"', 'file = "link.csv"')
    error = _error(campaign)
    assert error.field == "logs[0].file" and "outside the campaign" in error.message


@pytest.mark.parametrize("name", ["da\\u0000q.csv", "daq.csv\\n", "da\\tq.csv"])
def test_control_characters_in_a_file_name_are_refused(tmp_path, name):
    _edit(write_csv_run(tmp_path, "R1"), 'file = "daq.csv"', f'file = "{name}"')
    error = _error(tmp_path)
    assert error.field == "logs[0].file" and "no control characters" in error.message


@pytest.mark.parametrize("value", ["5", "[]", '"Europe/Atlantis"'])
def test_bad_campaign_time_zone_and_logs_are_input_errors(tmp_path, value):
    (tmp_path / "campaign.toml").write_text(f'schema = "flume-campaign/1"\ntime_zone = {value}\nlogs = 1.5\n')
    with pytest.raises(ManifestError) as info:
        load_campaign_defaults(tmp_path)
    assert "time_zone" in str(info.value) and "logs" in str(info.value)
