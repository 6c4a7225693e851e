"""The calibration registry: sensors that name a serial take their gain from calibrations.toml,
the entry valid on the run's date; its choice is kept in the run file and in the fingerprint."""
import datetime as dt
import hashlib
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from pipeline.calibrations import Calibration, load_calibrations
from pipeline.errors import ManifestError
from pipeline.ingest.campaign import ingest_campaign
from pipeline.manifest import load_campaign_defaults, load_run_manifest
from pipeline.store import read_run
from pipeline.synthetic.campaign import write_example_campaign

EARLY, LATE = "I20-C04-b12", "I25-C06-b12"  # dated 2026-03-09 and 2026-03-10
TWIN = "TWIN-b12"  # the EARLY run's raw files, dated 2026-03-10
#: sensor name -> unit; each gets the serial SN-<name> (the triggers keep gain = 1 in run.toml)
SERIALS = {"P1": "kPa", "P2": "kPa", "P3": "kPa", "P4": "kPa", "N1": "Pa", "U1": "Pa"}
GAIN_EARLY, GAIN_LATE = 10.0, 12.5


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    root = tmp_path_factory.mktemp("example") / "campaign"
    write_example_campaign(root, noise_scale=0.0, runs=[EARLY, LATE], video=False)
    return root


def _entries(serial: str, unit: str, late_gain: float = GAIN_LATE) -> str:
    return f"""
[[calibrations]]
serial = "{serial}"
gain = {GAIN_EARLY}
offset = -5.0
unit = "{unit}"
valid_from = 2026-01-12
valid_to = 2026-03-09
certificate = "{serial}-2026-01"

[[calibrations]]
serial = "{serial}"
gain = {late_gain}
offset = -4.0
unit = "{unit}"
valid_from = 2026-03-10  # recalibrated: the day after the last entry ends (both inclusive)
certificate = "{serial}-2026-03"
gain_rel_u = 0.004
"""


def _registry(late_gain_p1: float = GAIN_LATE, extra: str = "") -> str:
    body = "".join(_entries(f"SN-{name}", unit, late_gain_p1 if name == "P1" else GAIN_LATE)
                   for name, unit in SERIALS.items())
    return 'schema = "flume-calibrations/1"\n' + body + extra


def _use_serials(text: str) -> str:
    """A run.toml whose SERIALS sensors name a serial instead of gain/offset/unit."""
    head, *blocks = text.split("[[sensors]]")
    out = []
    for block in blocks:
        name = re.search(r'^name = "([^"]+)"', block, re.M).group(1)
        if name in SERIALS:
            block = re.sub(r"^(gain|offset|unit) = .*\n", "", block, flags=re.M)
            block = block.replace(f'name = "{name}"\n', f'name = "{name}"\nserial = "SN-{name}"\n')
        out.append(block)
    return "[[sensors]]".join([head, *out])


def _set_date(campaign, run_id: str, date: str | None) -> None:
    path = campaign / run_id / "run.toml"
    line = "" if date is None else f"date = {date}\n"
    path.write_text(re.sub(r"^date = .*\n", line, path.read_text(), count=1, flags=re.M))


@pytest.fixture
def campaign(example, tmp_path):
    root = tmp_path / "campaign"
    shutil.copytree(example, root)
    shutil.copytree(root / EARLY, root / TWIN)
    twin = root / TWIN / "run.toml"
    twin.write_text(twin.read_text().replace(f'run_id = "{EARLY}"', f'run_id = "{TWIN}"'))
    _set_date(root, TWIN, "2026-03-10T10:20:00Z")
    for run_id in (EARLY, LATE, TWIN):
        path = root / run_id / "run.toml"
        path.write_text(_use_serials(path.read_text()))
    (root / "calibrations.toml").write_text(_registry())
    return root


def _load(campaign, run_id=EARLY):
    return load_run_manifest(campaign / run_id, campaign)


def _edit_run(campaign, run_id: str, old: str, new: str) -> None:
    path = campaign / run_id / "run.toml"
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def _status(outcomes) -> dict[str, str]:
    return {o.run_id: o.status for o in outcomes}


# --- ingest --------------------------------------------------------------------------------


def test_each_run_takes_the_calibration_valid_on_its_date(campaign, tmp_path):
    out = tmp_path / "out"
    outcomes = ingest_campaign(campaign, out)
    assert _status(outcomes) == {EARLY: "done", LATE: "done", TWIN: "done"}, outcomes
    early, twin = (read_run(out / "runs" / f"{r}.h5") for r in (EARLY, TWIN))
    sha = hashlib.sha256((campaign / "calibrations.toml").read_bytes()).hexdigest()
    for name in SERIALS:
        a, b = early.channels[name], twin.channels[name]
        # the same raw volts: the offsets go with the baseline, the gains stay as their ratio
        assert np.abs(a.values).max() > 0
        np.testing.assert_allclose(b.values, a.values * GAIN_LATE / GAIN_EARLY, rtol=1e-9,
                                   atol=1e-9 * np.abs(b.values).max())
        for run, cert, valid in ((early, "2026-01", ["2026-01-12", "2026-03-09"]),
                                 (twin, "2026-03", ["2026-03-10", None])):
            meta = run.channels[name].meta
            assert meta["serial"] == f"SN-{name}"
            assert meta["calibration"] == {
                "serial": f"SN-{name}", "certificate": f"SN-{name}-{cert}", "valid_from": valid[0],
                "valid_to": valid[1], "file": "calibrations.toml", "file_sha256": sha}
    assert early.channels["P1"].meta["gain"] == GAIN_EARLY
    with h5py.File(out / "runs" / f"{EARLY}.h5") as f:  # also a plain attribute, for h5py users
        assert f["channels/P1"].attrs["serial"] == "SN-P1"
    assert twin.channels["P1"].meta["gain_si"] == GAIN_LATE * 1e3  # the calibration's kPa -> Pa
    # the run's stored manifest holds the resolved sensor: reduce reads gain_rel_u from it
    sensor = next(s for s in twin.manifest["sensors"] if s["name"] == "P1")
    assert sensor["gain_rel_u"] == 0.004 and sensor["unit"] == "kPa"
    assert "gain_rel_u" not in next(s for s in early.manifest["sensors"] if s["name"] == "P1")
    trigger = early.channels["TRIG"].meta
    assert trigger["gain"] == 1.0 and "calibration" not in trigger


def test_a_run_no_calibration_covers_fails_alone(campaign, tmp_path):
    _set_date(campaign, TWIN, "2025-06-01T10:00:00Z")
    outcomes = {o.run_id: o for o in ingest_campaign(campaign, tmp_path / "out")}
    assert outcomes[EARLY].status == outcomes[LATE].status == "done"
    failed = outcomes[TWIN]
    assert failed.status == "failed"
    assert failed.message.startswith(
        f"{TWIN}/run.toml: sensors[0].serial: no calibration of serial 'SN-P1'")
    assert "2025-06-01T10:00:00+00:00" in failed.message
    # the nearest entry is named, with its validity and certificate; every sensor is listed
    assert ("nearest: calibrations[0] (2026-01-12 to 2026-03-09, certificate 'SN-P1-2026-01')"
            in failed.message)
    assert "sensors[6].serial" in failed.message  # U1
    assert not (tmp_path / "out" / "runs" / f"{TWIN}.h5").exists()


def test_the_nearest_entries_are_those_either_side_of_the_date(campaign):
    text = _registry().replace("valid_from = 2026-03-10  #", "valid_from = 2026-03-20  #")
    (campaign / "calibrations.toml").write_text(text)
    with pytest.raises(ManifestError) as err:
        _load(campaign, TWIN)  # 2026-03-10: between the two entries
    assert "nearest: calibrations[0] (2026-01-12 to 2026-03-09, certificate 'SN-P1-2026-01'); " \
           "calibrations[1] (2026-03-20 onwards, certificate 'SN-P1-2026-03')" in err.value.message


def test_changing_a_calibration_re_ingests_only_the_runs_that_use_it(campaign, tmp_path):
    out = tmp_path / "out"
    assert set(_status(ingest_campaign(campaign, out)).values()) == {"done"}
    assert set(_status(ingest_campaign(campaign, out)).values()) == {"skipped"}
    # a new serial changes the file (and its sha256), not any run's calibration
    extra = _entries("SN-SPARE", "Pa")
    (campaign / "calibrations.toml").write_text(_registry(extra=extra))
    assert set(_status(ingest_campaign(campaign, out)).values()) == {"skipped"}
    # SN-P1's March gain: the two runs of March 10 take it, the run of March 9 does not
    (campaign / "calibrations.toml").write_text(_registry(late_gain_p1=12.0, extra=extra))
    assert _status(ingest_campaign(campaign, out)) == {EARLY: "skipped", LATE: "done", TWIN: "done"}
    twin = read_run(out / "runs" / f"{TWIN}.h5")
    assert twin.channels["P1"].meta["gain"] == 12.0
    sha = hashlib.sha256((campaign / "calibrations.toml").read_bytes()).hexdigest()
    assert twin.channels["P1"].meta["calibration"]["file_sha256"] == sha


# --- the run.toml side ---------------------------------------------------------------------


def test_gain_and_serial_together_is_an_error(campaign):
    _edit_run(campaign, EARLY, 'serial = "SN-P2"\n', 'serial = "SN-P2"\ngain = 9.9\n')
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert (err.value.file, err.value.field) == (f"{EARLY}/run.toml", "sensors[1].gain")
    assert "not both" in err.value.message and "'SN-P2'" in err.value.message


def test_a_unit_that_disagrees_with_the_calibration_names_both(campaign):
    _edit_run(campaign, EARLY, 'serial = "SN-P2"\n', 'serial = "SN-P2"\nunit = "Pa"\n')
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert err.value.field == "sensors[1].unit"
    assert "'Pa' differs from the unit 'kPa'" in err.value.message
    assert ("calibrations.toml calibrations[2] (2026-01-12 to 2026-03-09, "
            "certificate 'SN-P2-2026-01')") in err.value.message
    _edit_run(campaign, EARLY, 'unit = "Pa"\n', 'unit = "kPa"\n')  # the same unit is fine
    assert _load(campaign).sensors[1]["gain"] == GAIN_EARLY


def test_a_calibration_in_a_unit_of_another_kind_is_refused(campaign):
    _edit_run(campaign, EARLY, 'serial = "SN-P2"', 'serial = "SN-LC"')
    extra = _entries("SN-LC", "kN")
    (campaign / "calibrations.toml").write_text(_registry(extra=extra))
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert err.value.field == "sensors[1].serial"
    assert "is in 'kN', not a unit of a barrier_pressure sensor (Pa, kPa)" in err.value.message


def test_a_gain_uncertainty_that_disagrees_is_refused(campaign):
    _edit_run(campaign, LATE, 'serial = "SN-P1"\n', 'serial = "SN-P1"\ngain_rel_u = 0.02\n')
    with pytest.raises(ManifestError) as err:
        _load(campaign, LATE)
    assert err.value.field == "sensors[0].gain_rel_u" and "0.004" in err.value.message
    # the March 9 entry gives none: the run's own holds
    _edit_run(campaign, EARLY, 'serial = "SN-P1"\n', 'serial = "SN-P1"\ngain_rel_u = 0.02\n')
    assert _load(campaign).sensors[0]["gain_rel_u"] == 0.02


def test_a_run_without_a_date_that_names_a_serial_is_refused(campaign):
    _set_date(campaign, EARLY, None)
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert (err.value.file, err.value.field) == (f"{EARLY}/run.toml", "date")
    assert "required field is missing" in err.value.message
    assert "sensors[0].serial 'SN-P1'" in err.value.message


def test_a_run_date_that_is_no_date_is_refused(campaign):
    _set_date(campaign, EARLY, "10:20:00")  # a TOML local time
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert err.value.field == "date"
    assert "'10:20:00' is not a date or date-time" in err.value.message


def test_an_unknown_serial_lists_the_known_ones(campaign):
    _edit_run(campaign, EARLY, 'serial = "SN-P2"', 'serial = "SN-P9"')
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert err.value.field == "sensors[1].serial"
    assert ("serial 'SN-P9' is not in calibrations.toml (its serials: 'SN-N1', 'SN-P1'"
            in err.value.message)


def test_a_serial_without_calibrations_toml_is_refused(campaign):
    (campaign / "calibrations.toml").unlink()
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert err.value.field == "sensors[0].serial" and "no calibrations.toml" in err.value.message


def test_runs_without_serials_never_read_calibrations_toml(example, tmp_path):
    root = tmp_path / "campaign"
    shutil.copytree(example, root)
    (root / "calibrations.toml").write_text("not TOML at all [")
    assert "calibration" not in _load(root).sensors[0]


def test_campaign_toml_sensors_may_name_serials(campaign):
    # the same sensors in every run: campaign.toml gives them, each run's date picks the gain
    run = (campaign / EARLY / "run.toml").read_text()
    sensors = run[run.index("[[sensors]]"):]
    with (campaign / "campaign.toml").open("a") as f:
        f.write("\n" + sensors)
    for run_id in (EARLY, LATE):
        path = campaign / run_id / "run.toml"
        text = path.read_text()
        path.write_text(text[:text.index("[[sensors]]")])
    load_campaign_defaults(campaign)
    assert _load(campaign, EARLY).sensors[0]["gain"] == GAIN_EARLY
    assert _load(campaign, LATE).sensors[0]["gain"] == GAIN_LATE


def test_a_sensor_without_serial_still_needs_its_unit(campaign):
    _edit_run(campaign, EARLY, 'unit = "V"\n', "")
    with pytest.raises(ManifestError) as err:
        _load(campaign)
    assert err.value.field == "sensors[4].unit" and err.value.message == "required field is missing"


# --- calibrations.toml ---------------------------------------------------------------------


def _registry_error(campaign, text: str) -> ManifestError:
    (campaign / "calibrations.toml").write_text('schema = "flume-calibrations/1"\n' + text)
    with pytest.raises(ManifestError) as err:
        load_calibrations(campaign)
    assert err.value.file == "calibrations.toml"
    with pytest.raises(ManifestError) as through_run:  # a run that uses it fails with the same
        _load(campaign)
    assert str(through_run.value) == str(err.value)
    return err.value


ENTRY = """
[[calibrations]]
serial = "SN-P1"
gain = 10.0
unit = "kPa"
certificate = "C-1"
"""


def test_overlapping_entries_of_a_serial_name_both(campaign):
    err = _registry_error(campaign, ENTRY + "valid_from = 2026-01-01\nvalid_to = 2026-03-09\n"
                                   + ENTRY + "valid_from = 2026-03-09\n")
    assert err.field == "calibrations[1].valid_from"
    assert "serial 'SN-P1': calibrations[1] (2026-03-09 onwards, certificate 'C-1') overlaps " \
           "calibrations[0] (2026-01-01 to 2026-03-09, certificate 'C-1')" in err.message
    assert "inclusive" in err.message


def test_an_open_ended_entry_overlaps_every_later_one(campaign):
    other = ENTRY.replace("SN-P1", "SN-P2")
    err = _registry_error(campaign, ENTRY + "valid_from = 2026-01-01\n" + other
                          + "valid_from = 2026-01-01\n" + ENTRY + "valid_from = 2027-01-01\n")
    assert err.field == "calibrations[2].valid_from" and "calibrations[0]" in err.message
    assert "calibrations[1]" not in err.message  # another serial


@pytest.mark.parametrize(("text", "field", "message"), [
    ('valid_from = 2026-01-01\n', "calibrations[0].gain", "required field is missing"),
    ('valid_from = 2026-01-01\ncolour = "red"\n', "calibrations[0].colour", "unknown field"),
    ('valid_from = 2026-01-01\nunit = "psi"\n', "calibrations[0].unit", "'psi' is not one of"),
    ('valid_from = "09.03.2026"\n', "calibrations[0].valid_from", "'09.03.2026' is not allowed"),
    ('valid_from = 2026-03-01\nvalid_to = 2026-02-28\n', "calibrations[0].valid_to",
     "2026-02-28 is before valid_from 2026-03-01"),
    ('valid_from = 2026-01-01\ngain_rel_u = -0.1\n', "calibrations[0].gain_rel_u",
     "must be at least 0"),
    ('valid_from = 2026-01-01\noffset = nan\n', "calibrations[0].offset",
     "nan is not a finite number"),
])
def test_schema_errors_name_the_field(campaign, text, field, message):
    entry = ENTRY.replace("gain = 10.0\n", "") if field.endswith(".gain") else ENTRY
    entry = entry.replace('unit = "kPa"\n', "") if field.endswith(".unit") else entry
    err = _registry_error(campaign, entry + text)
    assert err.field == field and message in err.message, err


def test_the_file_must_say_its_schema(campaign):
    path = campaign / "calibrations.toml"
    path.write_text('schema = "flume-calibrations/2"\ncalibrations = []\n')
    with pytest.raises(ManifestError) as err:
        load_calibrations(campaign)
    assert err.value.field == "schema"
    path.write_text("[[calibrations]\n")
    with pytest.raises(ManifestError, match="calibrations.toml: TOML syntax error"):
        load_calibrations(campaign)


# --- what "valid on the run's date" means --------------------------------------------------


def _entry(valid_from, valid_to=None) -> Calibration:
    return Calibration(0, "SN", 1.0, 0.0, "Pa", valid_from, valid_to, "C")


D, T = dt.date, dt.datetime
UTC, CET = dt.UTC, dt.timezone(dt.timedelta(hours=1))


@pytest.mark.parametrize(("entry", "when", "covered"), [
    # dates: inclusive, each the whole of its day
    (_entry(D(2026, 3, 1), D(2026, 3, 9)), D(2026, 3, 9), True),
    (_entry(D(2026, 3, 1), D(2026, 3, 9)), T(2026, 3, 9, 23, 59, tzinfo=UTC), True),
    (_entry(D(2026, 3, 1), D(2026, 3, 9)), T(2026, 3, 1, 0, 0), True),
    (_entry(D(2026, 3, 1), D(2026, 3, 9)), D(2026, 3, 10), False),
    (_entry(D(2026, 3, 1)), T(2030, 1, 1, tzinfo=UTC), True),  # open-ended
    # a date is matched with the run's date as written, whatever its offset
    (_entry(D(2026, 3, 10)), T(2026, 3, 10, 0, 30, tzinfo=CET), True),
    # times with offsets compare as instants: 10:30+01:00 is 09:30Z
    (_entry(T(2026, 3, 9, 10, 0, tzinfo=UTC)), T(2026, 3, 9, 10, 30, tzinfo=CET), False),
    (_entry(T(2026, 3, 9, 9, 0, tzinfo=UTC)), T(2026, 3, 9, 10, 30, tzinfo=CET), True),
    # without an offset on either side: the wall clocks as written
    (_entry(T(2026, 3, 9, 10, 0)), T(2026, 3, 9, 10, 30, tzinfo=CET), True),
    (_entry(T(2026, 3, 9, 10, 0), T(2026, 3, 9, 10, 0)), T(2026, 3, 9, 10, 0), True),  # inclusive
    # a run dated by day must lie wholly inside
    (_entry(T(2026, 3, 9, 12, 0)), D(2026, 3, 9), False),
    (_entry(T(2026, 3, 9, 0, 0)), D(2026, 3, 9), True),
])
def test_validity(entry, when, covered):
    assert entry.covers(when) is covered


def test_a_run_dated_by_day_inside_a_recalibration_day_is_told_to_give_the_time(campaign):
    text = _registry().replace("valid_to = 2026-03-09\n", "valid_to = 2026-03-10T11:59:59Z\n")
    text = text.replace("valid_from = 2026-03-10  #", "valid_from = 2026-03-10T12:00:00Z  #")
    (campaign / "calibrations.toml").write_text(text)
    assert _load(campaign, LATE).sensors[0]["gain"] == GAIN_EARLY  # 10:20Z, before noon
    _set_date(campaign, LATE, "2026-03-10")
    with pytest.raises(ManifestError) as err:
        _load(campaign, LATE)
    assert ("begins or ends within that day; give the run's date with its time of day"
            in err.value.message)


# --- the documented example ----------------------------------------------------------------


@pytest.mark.parametrize("doc", ["README.md", "docs/calibrations.md"])
def test_the_documented_calibrations_toml_is_valid(tmp_path, doc):
    text = (Path(__file__).resolve().parents[2] / doc).read_text(encoding="utf-8")
    (block,) = re.findall(r'```toml\n((?:#[^\n]*\n)*schema = "flume-calibrations/1"\n.*?)```', text,
                          re.S)
    (tmp_path / "calibrations.toml").write_text(block)
    registry = load_calibrations(tmp_path)
    assert [c.certificate for c in registry.of("PT-1043")] == ["CAL-2026-0112-1043",
                                                                "CAL-2026-0310-1043"]
    assert registry.pick("PT-1043", D(2026, 3, 9)).gain == 9.94
    assert registry.pick("PT-1043", T(2026, 3, 10, 0, 5, tzinfo=UTC)).gain == 10.02
