"""Absolute times carry their zone: a TDMS log (UTC) and an untriggered LVM log (local time,
no zone in the file) written by the real writers, read by the real readers, aligned through the
zone the manifest gives. Every expected offset is worked out by hand from the zone's rules
(Central European Time: UTC+1, summer time UTC+2 from 01:00 UTC on the last Sunday of March to
01:00 UTC on the last Sunday of October), not by zoneinfo."""
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from pipeline.errors import InputError, ManifestError
from pipeline.ingest.calibrate import calibrate_logs
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log
from pipeline.manifest import load_run_manifest
from pipeline.synthetic.writers import waveform_properties, write_lvm, write_tdms

TDMS_HZ, LVM_HZ = 2000.0, 500.0
TRIGGER_S = 0.7  # log time of the trigger step in the TDMS log: run t = 0
LVM_LAG_S = 0.25  # the LVM logger starts this long after the TDMS one (true instants)
NORMAL_STEP_S = 0.95  # LVM log time of the basal step: run t = 0.95 + 0.25 - 0.7 = 0.5 s

RUN_TOML = """schema = "flume-run/1"
run_id = "R1"
{run_zone}
[flume]
inclination_deg = 20.0
width_m = 0.20

[material]
solid_fraction = 0.6
solid_density_kg_m3 = 2650.0
fluid_density_kg_m3 = 1000.0
d_max_m = 0.010

[barrier]
type = "check"
x_m = 2.50
height_m = 0.30

[[logs]]
name = "daq"
file = "daq.tdms"

[[logs]]
name = "basal"
file = "basal.lvm"
{log_zone}
[[sensors]]
name = "TRIG"
kind = "trigger"
log = "daq"
channel = "Barrier/TRIG"
unit = "V"

[[sensors]]
name = "P1"
kind = "barrier_pressure"
log = "daq"
channel = "Barrier/P1"
gain = 1000.0
unit = "Pa"
height_m = 0.015

[[sensors]]
name = "N1"
kind = "basal_normal"
log = "basal"
channel = "N1"
gain = 100.0
unit = "Pa"
x_m = 2.3
"""


def _campaign(tmp_path, tdms_start_utc: datetime, lvm_local: datetime, log_zone="", run_zone=""):
    """A run whose TDMS log starts at ``tdms_start_utc`` and whose LVM log's header states
    ``lvm_local`` (its logger's wall clock, naive)."""
    run = tmp_path / "R1"
    run.mkdir()
    t = np.arange(int(2 * TDMS_HZ)) / TDMS_HZ
    props = waveform_properties(1 / TDMS_HZ, tdms_start_utc, "V")
    ramp = np.clip((t - TRIGGER_S) * TDMS_HZ / 4 + 0.5, 0.0, 1.0)  # 50 % level exactly at TRIGGER_S
    write_tdms(run / "daq.tdms", {"Barrier/TRIG": (5.0 * ramp, props),
                                  "Barrier/P1": (np.where(t >= 1.0, 1.5, 0.0), props)})
    t2 = np.arange(int(2 * LVM_HZ)) / LVM_HZ
    write_lvm(run / "basal.lvm", {"N1": np.where(t2 >= NORMAL_STEP_S, 8.0, 0.0)}, units=["V"],
              delta_x_s=1 / LVM_HZ, start=lvm_local)
    (run / "run.toml").write_text(RUN_TOML.format(
        log_zone=f'time_zone = "{log_zone}"\n' if log_zone else "",
        run_zone=f'time_zone = "{run_zone}"\n' if run_zone else ""))
    return run


def _calibrate(tmp_path):
    manifest = load_run_manifest(tmp_path / "R1", tmp_path)
    specs = [LogSpec.from_manifest(entry, i) for i, entry in enumerate(manifest.logs)]
    logs = {s.name: read_log(manifest.resolve(s.file, f"{s.field}.file"), s) for s in specs}
    assert logs["daq"].start_time.tzinfo is not None and logs["basal"].start_time.tzinfo is None
    return calibrate_logs(manifest.sensors, logs, manifest.display_path, {s.name: s.file for s in specs},
                          manifest.log_clocks())


def _assert_aligned(channels, alignment):
    """The basal log's t = 0 is 0.7 - 0.25 = 0.45 s into it; its step lands at run t = 0.5 s."""
    assert alignment["basal"]["time_zero_s"] == pytest.approx(TRIGGER_S - LVM_LAG_S, abs=1e-6)
    n1 = channels["N1"]
    first_loaded = n1.t[np.argmax(n1.values > 400.0)]
    assert first_loaded == pytest.approx(NORMAL_STEP_S + LVM_LAG_S - TRIGGER_S, abs=0.5 / LVM_HZ)


# (TDMS start, UTC), the zone given, the offset of local time from UTC at the LVM's start
CASES = {
    "winter, CET": (datetime(2026, 1, 15, 10, 0, tzinfo=UTC), "Europe/Zurich", 1),
    "summer, CEST": (datetime(2026, 7, 15, 10, 0, tzinfo=UTC), "Europe/Zurich", 2),
    # clocks go forward at 01:00 UTC: the TDMS starts 0.5 s before it, the LVM 0.25 s after it
    # (LVM wall clock 03:00:00.25 CEST; a naive difference would be an hour off)
    "spring change": (datetime(2026, 3, 29, 0, 59, 59, 750000, tzinfo=UTC), "Europe/Zurich", 2),
    "before the spring change": (datetime(2026, 3, 29, 0, 59, 0, tzinfo=UTC), "Europe/Zurich", 1),
    # clocks go back at 01:00 UTC: 03:00 CEST becomes 02:00 CET; 02:30 local is then ambiguous,
    # 03:30 is not
    "autumn change, after": (datetime(2026, 10, 25, 2, 30, tzinfo=UTC), "Europe/Zurich", 1),
    "fixed offset": (datetime(2026, 5, 4, 8, 15, tzinfo=UTC), "+05:30", 5.5),
    "New York, summer": (datetime(2026, 6, 1, 15, 0, tzinfo=UTC), "America/New_York", -4),
    "UTC": (datetime(2026, 6, 1, 15, 0, tzinfo=UTC), "UTC", 0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_tdms_and_local_lvm_align_once_the_zone_is_given(tmp_path, case):
    tdms_start, zone, offset_h = CASES[case]
    lvm_local = (tdms_start + timedelta(seconds=LVM_LAG_S) + timedelta(hours=offset_h)).replace(tzinfo=None)
    _campaign(tmp_path, tdms_start, lvm_local, log_zone=zone)
    channels, flags, alignment = _calibrate(tmp_path)
    _assert_aligned(channels, alignment)
    assert "log_unsynced" not in flags


def test_spring_change_case_crosses_the_change():
    """The "spring change" case straddles 01:00 UTC: local wall clocks 01:59:59.75 and 03:00:00."""
    start, _, offset_h = CASES["spring change"]
    assert (start + timedelta(hours=1)).strftime("%H:%M:%S.%f") == "01:59:59.750000"
    lvm = start + timedelta(seconds=LVM_LAG_S) + timedelta(hours=offset_h)
    assert lvm.strftime("%H:%M:%S.%f") == "03:00:00.000000"


def test_zone_given_for_every_log_of_the_run(tmp_path):
    tdms_start = datetime(2026, 7, 15, 10, 0, tzinfo=UTC)
    lvm_local = (tdms_start + timedelta(seconds=LVM_LAG_S, hours=2)).replace(tzinfo=None)
    _campaign(tmp_path, tdms_start, lvm_local, run_zone="Europe/Zurich")  # also TDMS's: its UTC wins
    channels, _, alignment = _calibrate(tmp_path)
    _assert_aligned(channels, alignment)


def test_zone_from_campaign_toml(tmp_path):
    tdms_start = datetime(2026, 1, 15, 10, 0, tzinfo=UTC)
    lvm_local = (tdms_start + timedelta(seconds=LVM_LAG_S, hours=1)).replace(tzinfo=None)
    _campaign(tmp_path, tdms_start, lvm_local)
    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\ntime_zone = "Europe/Zurich"\n')
    channels, _, alignment = _calibrate(tmp_path)
    _assert_aligned(channels, alignment)


def test_local_time_without_zone_fails_the_run_naming_the_field(tmp_path):
    tdms_start = datetime(2026, 1, 15, 10, 0, tzinfo=UTC)
    _campaign(tmp_path, tdms_start, (tdms_start + timedelta(hours=1)).replace(tzinfo=None))
    with pytest.raises(InputError) as info:  # not a TypeError on naive minus aware
        _calibrate(tmp_path)
    assert info.value.file == "R1/run.toml" and info.value.field == "logs[1].time_zone"
    assert "'basal'" in info.value.message and "without a zone" in info.value.message


@pytest.mark.parametrize(("local", "words"), [
    (datetime(2026, 10, 25, 2, 30), "occurs twice"),  # 02:00-03:00 is lived twice
    (datetime(2026, 3, 29, 2, 30), "does not exist"),  # 02:00-03:00 is skipped
])
def test_local_time_a_dst_change_repeats_or_skips_is_refused(tmp_path, local, words):
    _campaign(tmp_path, datetime(2026, 10, 25, 0, 30, tzinfo=UTC), local, log_zone="Europe/Zurich")
    with pytest.raises(InputError) as info:
        _calibrate(tmp_path)
    assert info.value.field == "logs[1].time_zone" and words in info.value.message
    assert "'+01:00'" in info.value.message


def test_repeated_hour_resolved_by_a_fixed_offset(tmp_path):
    # 02:30:00.25 local, the second time round (CET, UTC+1): 01:30:00.25 UTC
    tdms_start = datetime(2026, 10, 25, 1, 30, tzinfo=UTC)
    _campaign(tmp_path, tdms_start, datetime(2026, 10, 25, 2, 30, 0, 250000), log_zone="+01:00")
    channels, _, alignment = _calibrate(tmp_path)
    _assert_aligned(channels, alignment)


@pytest.mark.parametrize("zone", ["Mars/Olympus_Mons", "Europe", "+25:00", "+01:75", "../etc/passwd", "CET+1"])
def test_unknown_zone_is_refused_by_the_loader(tmp_path, zone):
    _campaign(tmp_path, datetime(2026, 1, 15, tzinfo=UTC), datetime(2026, 1, 15, 1), log_zone=zone)
    with pytest.raises(ManifestError) as info:
        load_run_manifest(tmp_path / "R1", tmp_path)
    assert info.value.field == "logs[1].time_zone" and repr(zone) in info.value.message


def test_unknown_zone_in_campaign_toml_is_refused(tmp_path):
    from pipeline.manifest import load_campaign_defaults

    (tmp_path / "campaign.toml").write_text('schema = "flume-campaign/1"\ntime_zone = "Europe/Atlantis"\n')
    with pytest.raises(ManifestError) as info:
        load_campaign_defaults(tmp_path)
    assert info.value.file == "campaign.toml" and info.value.field == "time_zone"


def test_empty_and_nan_cells_in_an_lvm_trigger_column_do_not_hide_the_step(tmp_path):
    from pipeline.trigger import find_trigger_step

    t = np.arange(1000) / 1000.0
    trig = 5.0 * np.clip((t - 0.4) * 1000.0 / 4 + 0.5, 0.0, 1.0)  # 50 % at 0.400 s exactly
    path = tmp_path / "trig.lvm"
    write_lvm(path, {"TRIG": trig, "P1": np.zeros(t.size)}, units=["V", "V"], delta_x_s=1e-3,
              start=datetime(2026, 1, 15, 11))
    lines = path.read_text(encoding="latin-1").split("\n")
    first = next(i for i, line in enumerate(lines) if line.startswith("X_Value")) + 1
    for row, cell in [(100, ""), (400, "nan"), (402, "")]:  # one before the step, two on it
        fields = lines[first + row].split("\t")
        fields[1] = cell
        lines[first + row] = "\t".join(fields)
    path.write_text("\n".join(lines), encoding="latin-1")
    values = read_log(path, LogSpec(file=path.name)).channels["TRIG"].values
    assert np.flatnonzero(~np.isfinite(values)).tolist() == [100, 400, 402]  # as the file holds them
    step = find_trigger_step(values)
    assert step is not None and step.rising
    assert step.time_s(0.0, 1e-3, None) == pytest.approx(0.400, abs=1e-9)


def test_pipeline_ingest_aligns_tdms_with_a_local_lvm_once_the_zone_is_given(tmp_path):
    """End to end: the zone reaches calibration through ``pipeline ingest``, and without it the
    run fails alone naming the field."""
    from pipeline.cli import main
    from pipeline.store import read_run

    tdms_start, zone, offset_h = CASES["summer, CEST"]
    lvm_local = (tdms_start + timedelta(seconds=LVM_LAG_S) + timedelta(hours=offset_h)).replace(tzinfo=None)
    zoned, bare = tmp_path / "zoned", tmp_path / "bare"
    zoned.mkdir(), bare.mkdir()
    _campaign(zoned, tdms_start, lvm_local, log_zone=zone)
    _campaign(bare, tdms_start, lvm_local)
    assert main(["ingest", str(zoned), "--out", str(tmp_path / "out1")]) == 0
    run = read_run(tmp_path / "out1" / "runs" / "R1.h5")
    n1 = run.channels["N1"]
    assert n1.t[np.argmax(n1.values > 400.0)] == pytest.approx(NORMAL_STEP_S + LVM_LAG_S - TRIGGER_S, abs=0.5 / LVM_HZ)
    assert main(["ingest", str(bare), "--out", str(tmp_path / "out2")]) == 1
    assert not (tmp_path / "out2" / "runs" / "R1.h5").exists()
