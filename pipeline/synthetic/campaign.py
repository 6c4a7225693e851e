"""The bundled example campaign: seeded synthetic flume runs with known truth.

``write_example_campaign(DIR)`` (the ``pipeline example DIR`` command) writes

- ``DIR/campaign.toml``: shared defaults (flume width, material densities, Dmax, barrier
  position and height), merged under every run.toml (README, input contract);
- ``DIR/<run_id>/run.toml`` and two DAQ logs per run: ``daq`` (barrier sensors and a trigger
  copy) and ``basal`` (normal-stress plate, pore-pressure transducer and a trigger copy), each
  started at its own time before the trigger, at its own rate, in TDMS, LVM or delimited text;
  the trigger is a pulse, high from the gate opening (t = 0) to ``trigger_pulse_s``;
- ``DIR/<run_id>/side.avi`` (MJPG) or ``DIR/<run_id>/frames/`` (numbered 8-bit PNG or 16-bit
  TIFF frames): the side-view high-speed video (:mod:`pipeline.synthetic.video`), with the
  ``[video]`` table of README, input contract in run.toml;
- ``DIR/truth.json``: for every run the values its signals and video were generated from.

The campaign (:func:`plan_campaign`): two groups, 20 deg with Cs = 0.4 and 25 deg with
Cs = 0.6, each with a check dam and slit dams at b/Dmax = 1.2, 2.0, 3.0, 3.6 and 5.0; the design
coefficients follow Fig. 3 of the reference paper (:mod:`pipeline.synthetic.signals`).

Everything random comes from ``numpy.random.SeedSequence([seed, run index, stream])``: the same
seed gives byte-identical files, and writing a subset of runs gives the same runs.
"""
from __future__ import annotations

import json
import math
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.analytical.momentum import momentum_runup
from pipeline.physics import G_M_S2, froude_number, mixture_density
from pipeline.synthetic import signals as sg
from pipeline.synthetic import video as sv
from pipeline.synthetic import writers
from pipeline.synthetic.conditions import Conditions

DEFAULT_SEED = 20260314
TRUTH_SCHEMA = "flume-example-truth/1"
GENERATOR = "pipeline.synthetic"

# Geometry and material shared by all runs (campaign.toml; README, input contract).
FLUME_WIDTH_M = 0.20
BARRIER_X_M = 2.50
BARRIER_HEIGHT_M = 0.30
STATION_X_M = 2.30  # depth station and basal sensors
D_MAX_M = 0.010
SOLID_DENSITY_KG_M3 = 2650.0
FLUID_DENSITY_KG_M3 = 1000.0

#: Centre heights of the four barrier-face sensors, m (lowest first).
SENSOR_HEIGHTS_M = (0.015, 0.045, 0.075, 0.105)
#: Sensing area of a barrier load cell: a 20 mm diameter plate, m^2.
LOAD_CELL_AREA_M2 = round(math.pi * 0.010**2, 8)

#: (inclination_deg, solid_fraction, n_slits): the two groups of Fig. 3's legend.
GROUPS = ((20.0, 0.4, 2), (25.0, 0.6, 1))
#: b/Dmax of each group's barriers; 0 is the check dam.
B_OVER_DMAX = (0.0, 1.2, 2.0, 3.0, 3.6, 5.0)
FORMATS = ("tdms", "lvm", "delimited")

#: Flow-through speed ratio alpha_u = u2/u0 in the slits (paper eq. 3-5).
OUTFLOW_RATIO = 0.6
#: Earth-pressure coefficient k of eq. 5 behind the reflected shock: the deposit is pushed
#: together along the flume, so the passive Rankine value Kp = (1 + sin 30)/(1 - sin 30) = 3.
#: Stated in campaign.toml ([model] earth_pressure_k) so that the campaign's fit uses it.
SHOCK_EARTH_PRESSURE_K = 3.0
#: Relative scatter (uniform, +-) of the depth behind the shock about eq. 5.
SHOCK_DEPTH_SCATTER = 0.03
#: The plateau behind the shock lasts at least this long at the station before draining, s.
SHOCK_PLATEAU_S = 0.25
#: At-rest earth pressure coefficient of the drained skeleton, K0 = 1 - sin(30 deg).
K0 = 0.5
#: Runup R = RUNUP_FACTOR (alpha2/alpha1) (Fr/3.5)^(1/3) h, see :func:`_runup_ratio`.
RUNUP_FACTOR = 2.5

# Sensor noise (1 sigma) and zero-drift spread, SI (Pa, N, V); noise is scaled by noise_scale.
NOISE_SI = {"barrier_pressure": 30.0, "barrier_force": 0.01, "basal_normal": 4.0, "pore_pressure": 4.0, "trigger": 0.004}
DRIFT_SI = {"barrier_pressure": 120.0, "barrier_force": 0.04, "basal_normal": 25.0, "pore_pressure": 15.0, "trigger": 0.0}


# The side-view camera (README, input contract [video]; pipeline.synthetic.video).
#: (source, width_px, height_px, fps) by run index; every other run is VIDEO_DEFAULT. A PNG and a
#: TIFF run exercise the frame-folder readers with other frame sizes and rates (kept few and
#: small: PNG and TIFF frames are 4-15 times larger than MJPG ones).
VIDEO_SOURCES = {3: ("png", 384, 160, 125.0), 8: ("tiff", 256, 108, 100.0)}
VIDEO_DEFAULT = ("avi", 480, 200, 200.0)
#: The video runs this long after impact (the runup has settled to within a few % by then).
VIDEO_AFTER_IMPACT_S = 1.0
#: Shutter time, s: motion blur of a few mm at the front's speed.
VIDEO_EXPOSURE_S = 1e-3
#: Sensor noise of the camera, DN (8-bit scale), at video_noise_scale = 1.
VIDEO_NOISE_DN = 2.0
#: Frame file names in a frame folder, by source.
FRAME_PATTERN = {"png": "frame_{:05d}.png", "tiff": "frame_{:05d}.tif"}
#: The trigger pulse ends on a multiple of this, s: midway between two samples in every log
#: (all log rates are multiples of 500 Hz), where the interpolated 50 % crossing is exact.
TRIGGER_GRID_S = 0.002


class ExampleDirectoryError(FileExistsError):
    """The target folder holds something other than an earlier example campaign."""


# --------------------------------------------------------------------------------------------
# The plan of a run: every number its files and truth are made from
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SensorPlan:
    """One [[sensors]] entry and how its raw values are made (README, input contract).

    ``gain``/``offset`` map raw to the manifest ``unit``; ``drift_si`` and ``noise_si`` are in SI
    (Pa for pressures, N for a load cell, V for a trigger); ``raw_unit`` labels the file values.
    """

    name: str
    kind: str
    log: str
    channel: str
    unit: str
    raw_unit: str
    gain: float
    offset: float
    drift_si: float
    noise_si: float
    height_m: float | None = None
    area_m2: float | None = None
    x_m: float | None = None

    @property
    def si_per_unit(self) -> float:
        """SI value of one manifest unit (1000 for kPa)."""
        return 1000.0 if self.unit.startswith("k") else 1.0


@dataclass(frozen=True)
class LogPlan:
    """One DAQ file: its format and options, sampling and true start time.

    ``style`` picks a layout: LVM ``"v2-comma"`` (Decimal_Separator ',', X_Columns No) or
    ``"v0.92"`` (no Decimal_Separator key, X_Columns One); delimited ``"semicolon"`` (';',
    decimal ',', banner lines, units row, sample_rate_hz) or ``"comma-time"`` (',' with a time
    column in s).
    """

    name: str
    format: str
    style: str
    file: str
    sample_rate_hz: float
    pre_trigger_samples: int
    n_samples: int
    trigger_level_v: float

    @property
    def start_s(self) -> float:
        """True time of the first sample, s.

        The trigger step (t = 0) falls midway between samples ``pre_trigger_samples - 1`` and
        ``pre_trigger_samples``: the unbiased place for a step that a DAQ clock does not know
        of, and the one where the 50 % crossing interpolated between the two is exactly 0.
        """
        return -(self.pre_trigger_samples - 0.5) / self.sample_rate_hz

    def times(self) -> np.ndarray:
        """True sample times, s."""
        return (np.arange(self.n_samples) - (self.pre_trigger_samples - 0.5)) / self.sample_rate_hz


@dataclass(frozen=True)
class VideoPlan:
    """The side-view video of a run.

    ``source`` is ``"avi"`` (MJPG in an AVI file ``side.avi``), ``"png"`` (a folder ``frames``
    of 8-bit PNG frames) or ``"tiff"`` (16-bit TIFF frames holding 12 significant bits,
    MSB-aligned: value = 16 round(16 DN)); ``camera`` sets geometry, timing, LED and noise,
    ``flow`` the free surface drawn (:mod:`pipeline.synthetic.video`).
    """

    source: str
    file: str
    camera: sv.Camera
    flow: sv.FlowField
    look: sv.Look = sv.Look()

    @property
    def frame_pattern(self) -> str | None:
        """Frame file names in the folder (``None`` for a video file)."""
        return FRAME_PATTERN.get(self.source)


@dataclass(frozen=True)
class RunPlan:
    """One synthetic run: its design, continuous model and files."""

    index: int
    run_id: str
    date: datetime
    inclination_deg: float
    solid_fraction: float
    b_over_dmax: float
    n_slits: int
    density_kg_m3: float
    velocity_m_s: float
    depth_m: float
    alpha1_design: float
    alpha2_design: float
    front: sg.Front
    depth: sg.DepthHistory
    load: sg.FaceLoad
    pore: sg.PorePressureRatio
    logs: tuple[LogPlan, ...]
    sensors: tuple[SensorPlan, ...]
    gate_delay_s: float = 20.0  # DAQ started this long after ``date`` when the gate opened
    extra: dict[str, Any] = field(default_factory=dict)
    trigger_pulse_s: float | None = None  # the trigger falls here (None: it stays high)
    video: VideoPlan | None = None

    @property
    def barrier_type(self) -> str:
        return "check" if self.b_over_dmax == 0 else "slit"

    @property
    def slit_width_m(self) -> float:
        return round(self.b_over_dmax * D_MAX_M, 6)

    @property
    def open_fraction(self) -> float:
        """B = n_slits b / w (README, Reduction)."""
        return self.n_slits * self.slit_width_m / FLUME_WIDTH_M

    @property
    def face(self) -> sg.FaceHeight:
        return self.load.face

    @property
    def gate_time(self) -> datetime:
        return self.date + timedelta(seconds=self.gate_delay_s)

    def log(self, name: str) -> LogPlan:
        return next(log for log in self.logs if log.name == name)


def run_id_for(inclination_deg: float, solid_fraction: float, b_over_dmax: float) -> str:
    """``I20-C04-b12``: inclination, Cs x 10, b/Dmax x 10; ``chk`` for a check dam."""
    barrier = "chk" if b_over_dmax == 0 else f"b{round(b_over_dmax * 10):02d}"
    return f"I{round(inclination_deg):02d}-C{round(solid_fraction * 10):02d}-{barrier}"


def _rng(seed: int, index: int, stream: int, *more: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, index, stream, *more]))


def _runup_ratio(alpha1: float, alpha2: float, froude: float) -> float:
    """R/h = 2.5 (alpha2/alpha1) (Fr/3.5)^(1/3).

    With the linear face profile the force F' = p0 eta/2 needs material standing at
    eta >~ 2 (alpha2/alpha1) h for the lowest sensor's sustained pressure to stay below its
    frontal peak (README, Reduction: P_peak is the frontal peak); the factor 2.5 keeps it
    below ~80 %. The weak rise with Fr follows the paper (runup grows with Fr, section 2.2);
    the open fraction enters through alpha2 (wider slits: less load, lower runup).
    """
    return RUNUP_FACTOR * (alpha2 / alpha1) * (froude / 3.5) ** (1.0 / 3.0)


def _draw_flow(rng: np.random.Generator, inclination_deg: float, alpha1: float, alpha2: float) -> tuple[float, float, float]:
    """Draw (v, h, Fr): Fr in [2.8, 4.4], h in [0.030, 0.040] m, kept when 1.5 <= v <= 3 m/s
    and the runup stays below 0.27 m (under the 0.30 m barrier crest)."""
    for _ in range(1000):
        froude = rng.uniform(2.8, 4.4)
        depth = rng.uniform(0.030, 0.040)
        velocity = froude * math.sqrt(G_M_S2 * depth * math.cos(math.radians(inclination_deg)))
        if 1.5 <= velocity <= 3.0 and _runup_ratio(alpha1, alpha2, froude) * depth <= 0.27:
            return round(velocity, 4), round(depth, 5), froude
    raise RuntimeError("no admissible flow drawn")  # pragma: no cover - the ranges overlap widely


def _plan_dynamics(index: int, inclination_deg: float, solid_fraction: float, b_over_dmax: float,
                   n_slits: int, seed: int, tail_s: float, conditions: Conditions) -> dict[str, Any]:
    """Seeded flow, front, face height and solved face load, depth history and pore-pressure
    ratio of one run."""
    rng = _rng(seed, index, 0)
    rho = mixture_density(solid_fraction, SOLID_DENSITY_KG_M3, FLUID_DENSITY_KG_M3)
    # Fig. 3 design coefficients with a tiny scatter (alpha1 independent of b/Dmax)
    alpha1 = sg.alpha1_design(solid_fraction) * (1.0 + rng.uniform(-0.03, 0.03))
    alpha2 = sg.alpha2_design(solid_fraction, b_over_dmax) * (1.0 + rng.uniform(-0.02, 0.02))
    v, h, _ = _draw_flow(rng, inclination_deg, alpha1, alpha2)
    froude = froude_number(v, h, inclination_deg)
    band = sg.band_fraction(b_over_dmax)
    deceleration = rng.uniform(0.5, 1.5)  # drawn in any case: the other draws stay the example's
    if conditions.deceleration_m_s2 is not None:
        deceleration = conditions.deceleration_m_s2
    front = sg.Front(BARRIER_X_M, v, deceleration)
    hydrostatic = FLUID_DENSITY_KG_M3 / rho  # pore-pressure ratio of water at rest in the mix
    # lateral stress of the saturated deposit: K0 on the effective stress plus the pore water
    earth_k = K0 * (1.0 - hydrostatic) + hydrostatic
    static_gradient = earth_k * rho * G_M_S2 * math.cos(math.radians(inclination_deg))
    load = _face_load(rng, front.arrival_time_s, v, h, rho, alpha1, alpha2, froude, band, static_gradient, tail_s)
    open_fraction = n_slits * b_over_dmax * D_MAX_M / FLUME_WIDTH_M
    settle_end = front.arrival_time_s + load.face.runup_time_s + load.face.settle_time_s
    depth, speed = _depth_history(rng, front, h, froude, open_fraction, band, settle_end, conditions)
    pore = sg.PorePressureRatio(
        front=0.5 * hydrostatic,  # the coarse front is drier
        body=hydrostatic + 0.6 * (1.0 - hydrostatic),  # the body partly liquefied
        hydrostatic=hydrostatic,
        front_passage_s=depth.front_passage_s,
        rise_time_s=0.15,
        dissipation_start_s=settle_end,
        dissipation_time_s=0.8,
    )
    return {
        "density_kg_m3": rho, "velocity_m_s": v, "depth_m": h, "alpha1_design": alpha1,
        "alpha2_design": alpha2, "front": front, "depth": depth, "load": load, "pore": pore,
        "extra": {"shock_speed_m_s": speed, "earth_pressure_k": earth_k, "outflow_ratio": OUTFLOW_RATIO},
    }


def _face_load(rng: np.random.Generator, t_a: float, v: float, h: float, rho: float, alpha1: float,
               alpha2: float, froude: float, band: float, static_gradient: float, tail_s: float) -> sg.FaceLoad:
    """Face height (runup ~0.15 s after impact, settling over ~0.4 s) and the face load solved
    for P_peak = alpha1 rho v^2 and F'_peak = alpha2 rho v^2 h (README, Reduction)."""
    runup = _runup_ratio(alpha1, alpha2, froude) * h
    runup_time = rng.uniform(0.13, 0.18)
    spike_time = rng.uniform(0.003, 0.005)
    face = sg.FaceHeight(
        arrival_time_s=t_a,
        runup_m=runup,
        runup_time_s=runup_time,
        rise_exponent=sg.rise_exponent_for(h, spike_time, runup, runup_time),
        # the deposit left at the face: lower the more the slits drain (Fig. 3(b) band)
        deposit_m=runup * (0.75 - 0.35 * band),
        settle_time_s=rng.uniform(0.35, 0.45),
    )
    return sg.solve_face_load(
        face,
        p_peak_pa=alpha1 * rho * v**2,
        f_peak_n_per_m=alpha2 * rho * v**2 * h,
        lowest_sensor_m=SENSOR_HEIGHTS_M[0],
        barrier_height_m=BARRIER_HEIGHT_M,
        spike_time_s=spike_time,
        dynamic_time_s=0.6 * runup_time,  # the following flow's load peaks before the runup
        static_gradient_pa_m=static_gradient,
        t_end_s=t_a + tail_s,
    )


def _depth_history(rng: np.random.Generator, front: sg.Front, h: float, froude: float, open_fraction: float,
                   band: float, settle_end: float, conditions: Conditions) -> tuple[sg.DepthHistory, float]:
    """Depth at the station (surge, reflected shock, drainage) and the shock speed, m/s.

    The depth behind the shock follows the momentum approach: h1/h = eq. 5 at Fr, B,
    alpha_u = :data:`OUTFLOW_RATIO` and k = :data:`SHOCK_EARTH_PRESSURE_K` (rho1 = rho0), times
    1 + U(-3 %, 3 %) of measurement scatter, so a fit of eq. 5 to the campaign has a known
    answer (README, the example's truth). The shock speed follows from the mass balance across
    it (paper eq. 3). The face runup stays above h1 (1.2-1.8 h1 on the example). The shock's
    rise time and the surge exponent are the ``conditions``' (the example's: 0.015 s, 0.3); the
    plateau lasts at least 0.1 s after the rise.
    """
    ratio = momentum_runup(froude, open_fraction, OUTFLOW_RATIO, k=SHOCK_EARTH_PRESSURE_K)
    h1 = h * float(ratio) * (1.0 + rng.uniform(-SHOCK_DEPTH_SCATTER, SHOCK_DEPTH_SCATTER))
    speed = sg.shock_speed(front.velocity_m_s, h, h1, open_fraction, OUTFLOW_RATIO)
    t_s = sg.passage_time(STATION_X_M, front)
    t_shock = front.arrival_time_s + (BARRIER_X_M - STATION_X_M) / speed
    depth = sg.DepthHistory(
        depth_m=h,
        front_passage_s=t_s,
        peak_delay_s=min(rng.uniform(0.03, 0.05), 0.35 * (t_shock - t_s)),  # peak well before the shock
        surge_exponent=conditions.surge_exponent,
        shock_arrival_s=t_shock,
        shock_depth_m=h1,
        shock_rise_s=conditions.shock_rise_s,
        residual_depth_m=h1 * (0.85 - 0.35 * band),
        drain_start_s=max(settle_end, t_shock + max(SHOCK_PLATEAU_S, conditions.shock_rise_s + 0.1)),
        drain_time_s=0.6,
    )
    return depth, speed


def _plan_logs(index: int, seed: int, arrival_s: float) -> tuple[LogPlan, ...]:
    """The two logs: formats cycle over runs so every format carries both logs; each log has
    its own rate, pre-trigger length (0.3-0.8 s) and stop time (2.3-2.8 s after impact)."""
    rng = _rng(seed, index, 2)
    variant = (index // 3) % 2
    logs = []
    for k, name in enumerate(("daq", "basal")):
        fmt = FORMATS[(index + k) % 3]
        rate = (5000.0, 4000.0)[index % 2] if name == "daq" else (1000.0, 1000.0, 500.0)[index % 3]
        pre = int(round(rng.uniform(0.3, 0.8) * rate))
        post = int(round((arrival_s + rng.uniform(2.3, 2.8)) * rate))
        if fmt == "lvm":
            style, suffix = ("v2-comma", "v0.92")[(variant + k) % 2], ".lvm"
        elif fmt == "delimited":
            style = ("semicolon", "comma-time")[(variant + k) % 2]
            suffix = ".txt" if style == "semicolon" else ".csv"
        else:
            style, suffix = "tdms", ".tdms"
        logs.append(LogPlan(name, fmt, style, name + suffix, rate, pre, pre + post, round(rng.uniform(4.9, 5.1), 4)))
    return tuple(logs)


def _plan_trigger_and_video(index: int, seed: int, dynamics: dict[str, Any],
                            conditions: Conditions) -> tuple[float, VideoPlan]:
    """The trigger pulse's end and the side-view video of a run (random stream 5).

    The camera is started 0.05-0.15 s before the trigger and records until
    ``VIDEO_AFTER_IMPACT_S`` after impact; its clock is off by up to +-100 ppm. The trigger
    falls 1.2-1.8 s after it rose, at least 0.15 s before the video ends (both LED edges are
    filmed), on the :data:`TRIGGER_GRID_S` grid. The view: the four marker corners at
    :data:`video.NOMINAL_CORNERS_FRAC` of the frame, each moved by up to ~1.2 % of the width
    and 2 % of the height (a seeded pose: roll, keystone and scale differ per run).
    """
    rng = _rng(seed, index, 5)
    front = dynamics["front"]
    t_end = front.arrival_time_s + VIDEO_AFTER_IMPACT_S
    fall = rng.uniform(1.2, min(1.8, t_end - 0.15))
    fall = round(round(fall / TRIGGER_GRID_S) * TRIGGER_GRID_S, 6)
    source, width, height, fps = VIDEO_SOURCES.get(index, VIDEO_DEFAULT)
    t0 = -rng.uniform(0.05, 0.15)
    drift_ppm = rng.uniform(-100.0, 100.0)
    corners = np.array(sv.NOMINAL_CORNERS_FRAC) * [width, height]
    corners += rng.uniform(-1.0, 1.0, corners.shape) * [0.012 * width, 0.02 * height]
    homography = sv.homography_from_points(np.array(sv.MARKERS_XZ_M[:4]), corners)
    led = max(8, round(0.025 * width))
    led_roi = (round(0.0125 * width), height - led - max(2, round(0.015 * height)), led, led)
    fps_true = fps * (1.0 + drift_ppm * 1e-6)
    camera = sv.Camera(
        width_px=width, height_px=height,
        homography=tuple(tuple(float(h) for h in row) for row in homography),
        fps_nominal=fps, drift_ppm=float(drift_ppm), t0_s=float(t0),
        n_frames=int(np.floor((t_end - t0) * fps_true)) + 1,
        exposure_s=VIDEO_EXPOSURE_S, led_roi_px=led_roi, trigger_high_s=(0.0, fall),
        flicker_amplitude=float(rng.uniform(0.02, 0.04)), flicker_hz=100.0,  # 50 Hz mains
        flicker_phase_rad=float(rng.uniform(0.0, 2.0 * np.pi)),
        illumination_drift_per_s=float(rng.uniform(-0.02, 0.02)), noise_dn=VIDEO_NOISE_DN,
        shake_px=conditions.shake_px, shake_hz=conditions.shake_hz, shake_phase_rad=conditions.shake_phase_rad,
    )
    flow = sv.FlowField(dynamics["front"], dynamics["depth"], dynamics["load"].face, STATION_X_M,
                        dynamics["extra"]["shock_speed_m_s"])
    _check_view(camera)
    return fall, VideoPlan(source, "side.avi" if source == "avi" else "frames", camera, flow, conditions.look)


def _check_view(camera: sv.Camera) -> None:
    """The markers lie well inside the frame and the LED below the bed (outside the flow)."""
    for marker in camera.markers():
        u, v = marker["px"]
        if not (5 <= u <= camera.width_px - 6 and 5 <= v <= camera.height_px - 6):  # pragma: no cover
            raise RuntimeError(f"marker {marker} is not well inside the frame")
    lu, lv, lw, lh = camera.led_roi_px
    v, u = np.mgrid[lv:lv + lh, lu:lu + lw]
    _, z = sv.apply_homography(np.linalg.inv(camera.matrix), u, v)
    if not z.max() < -sv.BED_LINE_M - 0.003:  # pragma: no cover - the pose jitter is small
        raise RuntimeError("the LED is not below the bed")


def _calibration(rng: np.random.Generator, si_per_volt: float, zero_volts: float, si_per_unit: float) -> tuple[float, float]:
    """A calibration-sheet gain (manifest unit per raw unit) and offset (manifest unit)."""
    gain_si = si_per_volt * (1.0 + rng.uniform(-0.02, 0.02))
    gain = round(gain_si / si_per_unit, 6)
    return gain, round(-zero_volts * gain, 6)


def _plan_sensors(index: int, seed: int, logs: tuple[LogPlan, ...]) -> tuple[SensorPlan, ...]:
    """Barrier sensors (a load cell at slot 3 or at the lowest slot on every third run; kPa
    on odd runs), basal N1 and U1 at the depth station, and one trigger copy per log."""
    rng = _rng(seed, index, 3)
    daq, basal = logs
    group_of = {"daq": "Barrier", "basal": "Basal"}

    def channel(log: LogPlan, name: str) -> str:
        group = "Sync" if name.startswith("TRIG") else group_of[log.name]
        return f"{group}/{name}" if log.format == "tdms" else name

    def drift(kind: str) -> float:
        return round(float(rng.normal(0.0, DRIFT_SI[kind])), 6)

    load_cell_slot = {2: 2, 5: 0, 8: 2, 11: 0}.get(index)
    pressure_unit = "kPa" if index % 2 else "Pa"
    basal_unit = "kPa" if index % 4 == 2 else "Pa"
    sensors = []
    for slot, height in enumerate(SENSOR_HEIGHTS_M):
        if slot == load_cell_slot:
            name = f"LC{slot + 1}"
            gain, offset = round(0.25 * (1.0 + rng.uniform(-0.02, 0.02)), 6), 0.0  # N per mV bridge output
            sensors.append(SensorPlan(name, "barrier_force", "daq", channel(daq, name), "N", "mV", gain, offset,
                                      drift("barrier_force"), NOISE_SI["barrier_force"], height_m=height,
                                      area_m2=LOAD_CELL_AREA_M2))
        else:
            name = f"P{slot + 1}"
            unit_si = 1000.0 if pressure_unit == "kPa" else 1.0
            gain, offset = _calibration(rng, 10000.0, 0.5, unit_si)  # 0.5-4.5 V transducer, 40 kPa span
            sensors.append(SensorPlan(name, "barrier_pressure", "daq", channel(daq, name), pressure_unit, "V", gain,
                                      offset, drift("barrier_pressure"), NOISE_SI["barrier_pressure"], height_m=height))
    sensors.append(SensorPlan("TRIG", "trigger", "daq", channel(daq, "TRIG"), "V", "V", 1.0, 0.0, 0.0,
                              NOISE_SI["trigger"]))
    unit_si = 1000.0 if basal_unit == "kPa" else 1.0
    gain, offset = _calibration(rng, 2500.0, 0.5, unit_si)  # 10 kPa span plate
    sensors.append(SensorPlan("N1", "basal_normal", "basal", channel(basal, "N1"), basal_unit, "V", gain, offset,
                              drift("basal_normal"), NOISE_SI["basal_normal"], x_m=STATION_X_M))
    gain, offset = _calibration(rng, 40.0, 0.3, unit_si)  # Pa per mV bridge transducer
    sensors.append(SensorPlan("U1", "pore_pressure", "basal", channel(basal, "U1"), basal_unit, "mV", gain, offset,
                              drift("pore_pressure"), NOISE_SI["pore_pressure"], x_m=STATION_X_M))
    sensors.append(SensorPlan("TRIG_BASAL", "trigger", "basal", channel(basal, "TRIG"), "V", "V", 1.0, 0.0, 0.0,
                              NOISE_SI["trigger"]))
    return tuple(sensors)


#: Seconds of record after impact used to search maxima and static loads; the logs stop
#: 2.3-2.8 s after impact.
TAIL_S = 2.3


def campaign_run_ids() -> list[str]:
    """The run ids of the example campaign, in order (the same for every seed)."""
    return [run_id_for(inclination, cs, b) for inclination, cs, _ in GROUPS for b in B_OVER_DMAX]


def plan_campaign(seed: int = DEFAULT_SEED, runs: list[str] | None = None,
                  conditions: Conditions | None = None) -> list[RunPlan]:
    """The runs of the example campaign, in order (deterministic in ``seed``).

    Parameters
    ----------
    seed : int
    runs : list of str, optional
        Only these run ids; each is planned exactly as in the full campaign.
    conditions : Conditions, optional
        Harder footage for every run (:mod:`pipeline.synthetic.conditions`); default the
        example's.
    """
    conditions = conditions or Conditions()
    known = campaign_run_ids()
    unknown = sorted(set(runs or ()) - set(known))
    if unknown:
        raise ValueError(f"unknown run ids {unknown}; the campaign has {known}")
    plans = []
    for g, (inclination, solid_fraction, n_slits) in enumerate(GROUPS):
        for j, b_over_dmax in enumerate(B_OVER_DMAX):
            index = g * len(B_OVER_DMAX) + j
            if runs is not None and known[index] not in runs:
                continue
            dynamics = _plan_dynamics(index, inclination, solid_fraction, b_over_dmax, n_slits, seed, TAIL_S,
                                      conditions)
            logs = _plan_logs(index, seed, dynamics["front"].arrival_time_s)
            trigger_pulse_s, video = _plan_trigger_and_video(index, seed, dynamics, conditions)
            plans.append(RunPlan(
                index=index,
                run_id=run_id_for(inclination, solid_fraction, b_over_dmax),
                date=datetime(2026, 3, 9 + g, 9, 30, tzinfo=UTC) + timedelta(minutes=50 * j),
                inclination_deg=inclination,
                solid_fraction=solid_fraction,
                b_over_dmax=b_over_dmax,
                n_slits=n_slits if b_over_dmax > 0 else 0,
                logs=logs,
                sensors=_plan_sensors(index, seed, logs),
                trigger_pulse_s=trigger_pulse_s,
                video=video,
                **dynamics,
            ))
    return plans


# --------------------------------------------------------------------------------------------
# Signals of a run
# --------------------------------------------------------------------------------------------


def true_values_si(plan: RunPlan, sensor: SensorPlan, t: np.ndarray) -> np.ndarray:
    """The noise-free physical value a sensor sees at true times t, SI (Pa, N or V)."""
    if sensor.kind == "barrier_pressure":
        return sg.face_pressure(sensor.height_m, t, plan.load)
    if sensor.kind == "barrier_force":
        return sg.face_pressure(sensor.height_m, t, plan.load) * sensor.area_m2
    sigma = sg.basal_normal_stress(sg.approach_depth(t, plan.depth), plan.density_kg_m3, plan.inclination_deg)
    if sensor.kind == "basal_normal":
        return sigma
    if sensor.kind == "pore_pressure":
        return sg.pore_pressure(sigma, sg.pore_pressure_ratio(t, plan.pore))
    if sensor.kind == "trigger":
        return sg.trigger_voltage(t, plan.log(sensor.log).trigger_level_v, plan.trigger_pulse_s)
    raise ValueError(f"unknown sensor kind {sensor.kind!r}")


def raw_values(plan: RunPlan, sensor: SensorPlan, seed: int, noise_scale: float) -> np.ndarray:
    """The raw file values of a sensor over its log (raw volts or mV)."""
    log = plan.log(sensor.log)
    unit = sensor.si_per_unit
    index = [s.name for s in plan.sensors].index(sensor.name)
    return sg.raw_reading(
        true_values_si(plan, sensor, log.times()) / unit,
        gain=sensor.gain,
        offset=sensor.offset,
        baseline_drift=sensor.drift_si / unit,
        noise_std=sensor.noise_si * noise_scale / unit,
        rng=_rng(seed, plan.index, 4, index),
    )


# --------------------------------------------------------------------------------------------
# Truth
# --------------------------------------------------------------------------------------------


def run_truth(plan: RunPlan, noise_scale: float, video: bool = True, video_noise_scale: float = 1.0) -> dict[str, Any]:
    """The truth.json entry of a run, computed from the continuous noise-free model (with the
    ``video`` entry when the run has a video written): the reduced quantities, then each
    model's rule and parameters, then the sensors' noise, the logs and the trigger."""
    return {
        **_quantities_truth(plan),
        **_front_truth(plan),
        **_depth_truth(plan),
        **_face_truth(plan),
        **_load_truth(plan),
        **_sensors_truth(plan, noise_scale),
        **({"video": video_truth_entry(plan, video_noise_scale)} if video and plan.video is not None else {}),
    }


def _quantities_truth(plan: RunPlan) -> dict[str, Any]:
    """What the reduction measures, from the noise-free model: v, h, rho, Fr, the peaks, the
    coefficients, runup, h1, the static load, and when each maximum occurs."""
    rho, v = plan.density_kg_m3, plan.velocity_m_s
    load, face, depth = plan.load, plan.face, plan.depth
    t_a = plan.front.arrival_time_s
    t_end = t_a + TAIL_S
    t_p, p_peak = sg.frontal_peak(load, SENSOR_HEIGHTS_M[0])
    t_f, f_peak = sg.force_peak(load, BARRIER_HEIGHT_M, t_end)
    _, runup = sg.refined_max(lambda t: sg.face_height(t, face), t_a, t_end, n=40001)
    _, depth_max = sg.refined_max(lambda t: sg.approach_depth(t, depth), depth.front_passage_s, depth.shock_arrival_s)
    _, shock_depth = sg.refined_max(lambda t: sg.approach_depth(t, depth), depth.shock_arrival_s, depth.drain_start_s)
    # static: the settled deposit's earth pressure, the model's limit at late times
    static_f = float(sg.force_per_width(np.array([t_end + 60.0]), load, BARRIER_HEIGHT_M)[0])
    froude = froude_number(v, depth_max, plan.inclination_deg)
    return {
        "barrier_type": plan.barrier_type,
        "inclination_deg": plan.inclination_deg,
        "solid_fraction": plan.solid_fraction,
        "b_over_dmax": plan.b_over_dmax,
        "B": plan.open_fraction,
        "velocity_m_s": v,
        "depth_m": depth_max,
        "density_kg_m3": rho,
        "froude": float(froude),
        "p_peak_pa": p_peak,
        "f_peak_n_per_m": f_peak,
        "alpha1": p_peak / (rho * v**2),
        "alpha2": f_peak / (rho * v**2 * depth_max),
        "runup_m": runup,
        "runup_ratio": runup / depth_max,
        "shock_depth_m": shock_depth,
        "static_f_n_per_m": static_f,
        "arrival_time_s": t_a,
        # when the maxima occur, true time, s (runup and depth have flat tops: their analytic times)
        "peak_times_s": {"p_peak": t_p, "f_peak": t_f, "runup": t_a + face.runup_time_s, "depth": depth.peak_time_s},
        "gate_time_utc": plan.gate_time.strftime("%Y-%m-%dT%H:%M:%SZ"),
        "design": {"alpha1": plan.alpha1_design, "alpha2": plan.alpha2_design},
    }


def _front_truth(plan: RunPlan) -> dict[str, Any]:
    """The front's motion: its rule and parameters."""
    t_a = plan.front.arrival_time_s
    return {
        "front": {
            "rule": "x_f(t) = u0 t - d t^2/2 for 0 <= t <= t_a (x from the gate), x_b after; v = u0 - d t_a",
            "barrier_x_m": plan.front.barrier_x_m,
            "initial_velocity_m_s": plan.front.initial_velocity_m_s,
            "deceleration_m_s2": plan.front.deceleration_m_s2,
            "arrival_time_s": t_a,
        },
    }


def _depth_truth(plan: RunPlan) -> dict[str, Any]:
    """The depth at the station: the surge, the reflected shock (eq. 5) and the drain."""
    depth = plan.depth
    return {
        "depth_history": {
            "rule": "h = h_max (xi e^(1-xi))^q, xi = (t - t_s)/tau, until the shock; smoothstep to h1 "
                    "over shock_rise_s; smoothstep down to residual_depth_m from drain_start_s",
            "shock_depth_rule": "h1/h = eq. 5 at the run's Fr and B with alpha_u = outflow_velocity_ratio, "
                                "k = earth_pressure_k, rho1/rho0 = 1, times 1 + U(-scatter, +scatter)",
            "earth_pressure_k": SHOCK_EARTH_PRESSURE_K,
            "scatter": SHOCK_DEPTH_SCATTER,
            "station_x_m": STATION_X_M,
            "front_passage_s": depth.front_passage_s,
            "peak_time_s": depth.peak_time_s,
            "surge_exponent": depth.surge_exponent,
            "shock_arrival_s": depth.shock_arrival_s,
            "shock_speed_m_s": plan.extra["shock_speed_m_s"],
            "outflow_velocity_ratio": plan.extra["outflow_ratio"],
            "shock_rise_s": depth.shock_rise_s,
            "shock_depth_m": depth.shock_depth_m,
            "residual_depth_m": depth.residual_depth_m,
            "drain_start_s": depth.drain_start_s,
            "drain_time_s": depth.drain_time_s,
        },
    }


def _face_truth(plan: RunPlan) -> dict[str, Any]:
    """The material height at the barrier face: the runup and the settling."""
    face = plan.face
    return {
        "face_height": {
            "rule": "eta = R (1 - (1 - u/T_R)^m) for 0 <= u = t - t_a <= T_R, then "
                    "eta_s + (R - eta_s) exp(-((u - T_R)/T_s)^2)",
            "runup_m": face.runup_m,
            "runup_time_s": face.runup_time_s,
            "rise_exponent": face.rise_exponent,
            "deposit_m": face.deposit_m,
            "settle_time_s": face.settle_time_s,
        },
    }


def _load_truth(plan: RunPlan) -> dict[str, Any]:
    """The load on the face: the pressure profile, the frontal spike, the dynamic and the static load."""
    load = plan.load
    return {
        "pressure_profile": sg.PRESSURE_PROFILE_RULE,
        "face_load": {
            "rule": "p0 = A_s (x e^(1-x))^2 with x = u/tau_s, + A_d y e^(1-y) with y = u/T_d, + k_s eta",
            "spike_pa": load.spike_pa,
            "spike_time_s": load.spike_time_s,
            "dynamic_pa": load.dynamic_pa,
            "dynamic_time_s": load.dynamic_time_s,
            "static_gradient_pa_m": load.static_gradient_pa_m,
            "earth_pressure_k": plan.extra["earth_pressure_k"],
            "lowest_sensor_m": SENSOR_HEIGHTS_M[0],
            "barrier_height_m": BARRIER_HEIGHT_M,
        },
        "basal": {
            "rule": "sigma = rho g cos(theta) h(t); u = lambda(t) sigma",
            "x_m": STATION_X_M,
        },
        "pore_pressure_ratio": {
            "rule": "lambda = front + (body - front)(1 - exp(-(t - t_s)/rise)) from t_s, relaxing to "
                    "hydrostatic as exp(-(t - start)/dissipation) from dissipation_start_s; 0 before t_s",
            "front": plan.pore.front,
            "body": plan.pore.body,
            "hydrostatic": plan.pore.hydrostatic,
            "rise_time_s": plan.pore.rise_time_s,
            "dissipation_start_s": plan.pore.dissipation_start_s,
            "dissipation_time_s": plan.pore.dissipation_time_s,
        },
    }


def _sensors_truth(plan: RunPlan, noise_scale: float) -> dict[str, Any]:
    """The basal stresses, pore pressure, the sensors' noise and drift, the logs and the trigger."""
    return {
        "noise_std": {s.name: s.noise_si * noise_scale for s in plan.sensors},
        "baseline_drift": {s.name: s.drift_si for s in plan.sensors},
        "logs": {
            log.name: {"format": log.format, "file": log.file, "start_s": log.start_s,
                       "sample_rate_hz": log.sample_rate_hz, "n_samples": log.n_samples}
            for log in plan.logs
        },
        "trigger": {
            "rule": "every log's trigger sensor reads its level from t = 0 (the gate opening) until fall_s, 0 "
                    "otherwise; both edges fall midway between two samples of every log",
            "rise_s": 0.0,
            "fall_s": plan.trigger_pulse_s,
            "level_v": {log.name: log.trigger_level_v for log in plan.logs},
        },
    }


def video_truth(plan: RunPlan, t: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The per-frame truth of a run's video, at DAQ times ``t`` (default: its frame times).

    Parameters
    ----------
    plan : RunPlan
        From :func:`plan_campaign` (the same seed and run as the files).
    t : ndarray, s, optional
        DAQ times; default the frames' mid-exposure times.

    Returns
    -------
    dict of str to ndarray
        ``t_s``; ``front_x_m`` (x_f, the most downstream material on the bed),
        ``depth_at_station_m`` (h(t) at ``depth_station_x_m``), ``face_height_m`` (material
        height at the barrier face), the tracks of README, Commands; ``led_fraction`` (the
        share of each exposure during which the trigger, hence the LED, was on).
    """
    camera = plan.video.camera
    t = sv.frame_times(camera) if t is None else np.asarray(t, dtype=float)
    return {"t_s": t, **sv.track_truth(plan.video.flow, t), "led_fraction": sv.led_fraction(t, camera)}


def video_truth_entry(plan: RunPlan, video_noise_scale: float = 1.0) -> dict[str, Any]:
    """The ``video`` entry of a run's truth: camera, timing, sync, scale, appearance and the
    per-frame tracks (the targets v, h and runup stay the run's ``velocity_m_s``, ``depth_m``
    and ``runup_m``)."""
    video, camera = plan.video, plan.video.camera
    look, flow = video.look, video.flow
    x_lo, x_hi = sv.view_x_range_m(camera)
    station = sv.local_scale_px_per_m(camera.matrix, STATION_X_M, 0.0)
    face = sv.local_scale_px_per_m(camera.matrix, BARRIER_X_M, 0.0)
    frames = video_truth(plan)
    return {
        "file": video.file,
        "source": {"avi": "MJPG in AVI, 8-bit grey (decodes to 3 equal channels)",
                   "png": "folder of 8-bit grey PNG frames",
                   "tiff": "folder of 16-bit grey TIFF frames (deflate), 12 significant bits MSB-aligned: "
                           "value = 16 round(16 DN), i.e. about 256 x the 8-bit scale"}[video.source],
        "source_type": video.source,
        "frame_pattern": video.frame_pattern,
        "bit_depth": 16 if video.source == "tiff" else 8,
        "fps_nominal": camera.fps_nominal,
        "drift_ppm": camera.drift_ppm,
        "fps_true_hz": camera.fps_true,
        "t_cam0_s": camera.t0_s,
        "timing_rule": "frame k (0-based) is exposed around DAQ time t_cam0_s + k / (fps_nominal (1 + drift_ppm 1e-6)) "
                       "(mid-exposure), for exposure_s",
        "n_frames": camera.n_frames,
        "frame_size_px": [camera.width_px, camera.height_px],
        "exposure_s": camera.exposure_s,
        "homography_bed_to_px": [list(row) for row in camera.homography],
        "homography_rule": "[u, v, 1] ~ H [x, z, 1]; u column, v row, pixel centres at integers; x along the bed "
                           "from the gate, z normal to the bed, m",
        "markers": camera.markers(),
        "view_x_range_m": [round(x_lo, 4), round(x_hi, 4)],
        "station_x_m": STATION_X_M,
        "px_per_m": {"station": {"along_x": station[0], "along_z": station[1]},
                     "face": {"along_x": face[0], "along_z": face[1]}},
        "led_roi_px": list(camera.led_roi_px),
        "led_rule": "the LED is lit while the DAQ trigger is high; a frame's LED brightness is "
                    "led_off_dn + (led_on_dn - led_off_dn) * (the share of its exposure inside [rise_s, fall_s])",
        "t_pulse_s": camera.trigger_high_s[1],
        "trigger_rise_s": camera.trigger_high_s[0],
        "flow_field": {
            "rule": "eta(x,t) = eta_ap(x,t) + w(x) (face_height(t) - eta_ap(x_b,t)); eta_ap = surge + (held - surge) "
                    "S((t - t_sh(x))/shock_rise_s); surge = depth_m f((t - t_p(x))/tau)^q as at the station with t_p(x) "
                    "the front's passage time; t_sh(x) = t_a + (x_b - x)/shock_speed; w = 1 - S((x_b - x)/face_blend_m); "
                    "S the smoothstep; eta(x_s, t) is depth_history, eta(x_b, t) face_height",
            "face_blend_m": flow.face_blend_m,
            "shock_speed_m_s": flow.shock_speed_m_s,
            "material_motion": "a plug at the front speed u0 - d t (v after impact) upstream of the reflected shock, "
                               "at rest behind it (the grain texture moves with it)",
        },
        "appearance": {
            "backdrop_dn": look.backdrop_dn, "backdrop_texture_rel": look.backdrop_texture,
            "vignette_rel": look.vignette, "gradient_rel": look.gradient,
            "structure_below_bed_dn": look.structure_dn, "bed_line_dn": look.bed_line_dn,
            "plate_dn": look.plate_dn, "material_dn": look.material_dn,
            "grain_contrast_dn": look.grain_contrast_dn, "led_off_dn": look.led_off_dn, "led_on_dn": look.led_on_dn,
            "noise_dn": camera.noise_dn * video_noise_scale,
            "flicker_amplitude_rel": camera.flicker_amplitude, "flicker_hz": camera.flicker_hz,
            "flicker_phase_rad": camera.flicker_phase_rad,
            "illumination_drift_per_s": camera.illumination_drift_per_s,
            "lamp_rule": "backdrop and material scale with (1 + a sinc(f T) cos(2 pi f t + phase)) (1 + r (t - t_cam0)); "
                         "the LED does not",
        },
        **({"shake": {
            "amplitude_px": camera.shake_px, "hz": camera.shake_hz, "phase_rad": list(camera.shake_phase_rad),
            "rule": "frame at DAQ time t shifted by (A (sin(w tau + p_u) - sin p_u), 0.6 A (sin(1.37 w tau + p_v) - "
                    "sin p_v)) px, tau = t - t_cam0, w = 2 pi hz: frame 0 is where the markers were measured",
        }} if camera.shake_px > 0 else {}),
        "frames": {key: value.tolist() for key, value in frames.items()},
    }


def campaign_truth(plans: list[RunPlan], seed: int, noise_scale: float, video: bool = True,
                   video_noise_scale: float = 1.0, conditions: Conditions | None = None) -> dict[str, Any]:
    """The truth.json document for the given runs."""
    return {
        "schema": TRUTH_SCHEMA,
        "seed": seed,
        "generator": GENERATOR,
        "g_m_s2": G_M_S2,
        "noise_scale": float(noise_scale),
        **({"video_noise_scale": float(video_noise_scale)} if video else {}),
        **({"conditions": conditions.truth()} if conditions is not None else {}),
        "conventions": {
            "time": "true time t, s: t = 0 at the gate opening, which is the trigger's rising step; in every "
                    "log the step falls midway between two samples (the interpolated 50 % crossing is t = 0); the "
                    "trigger falls again at trigger.fall_s (also midway between samples); video times are DAQ times",
            "units": "SI; noise_std and baseline_drift in Pa for pressure sensors, N for load cells, V for triggers",
            "depth_m": "maximum approach depth at the depth station before the reflected shock arrives",
            "p_peak_pa": "frontal-impact peak of p at the lowest barrier sensor's height",
            "f_peak_n_per_m": "maximum in time of the exact integral of p over the barrier height",
            "shock_depth_m": "plateau depth behind the reflected shock at the depth station",
            "static_f_n_per_m": "force per unit width of the settled deposit (late-time limit)",
        },
        "runs": {plan.run_id: _plain(run_truth(plan, noise_scale, video, video_noise_scale)) for plan in plans},
    }


def _plain(value: Any) -> Any:
    """numpy scalars as plain Python numbers, so the returned truth equals truth.json's."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


# --------------------------------------------------------------------------------------------
# Manifests (TOML text written directly: a fixed structure)
# --------------------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, datetime):
        return value.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    if isinstance(value, str):
        return json.dumps(value)  # a valid TOML basic string
    raise TypeError(f"no TOML form for {value!r}")


def _toml_table(header: str, items: dict[str, Any]) -> str:
    lines = [header] + [f"{key} = {_toml_value(value)}" for key, value in items.items() if value is not None]
    return "\n".join(lines) + "\n"


def campaign_toml() -> str:
    """campaign.toml: the defaults every run shares (README, input contract)."""
    return "\n".join([
        "# Example campaign written by pipeline.synthetic; merged under every run.toml (run wins).",
        'schema = "flume-campaign/1"\n',
        _toml_table("[flume]", {"width_m": FLUME_WIDTH_M}),
        _toml_table("[material]", {"solid_density_kg_m3": SOLID_DENSITY_KG_M3,
                                   "fluid_density_kg_m3": FLUID_DENSITY_KG_M3, "d_max_m": D_MAX_M}),
        _toml_table("[barrier]", {"x_m": BARRIER_X_M, "height_m": BARRIER_HEIGHT_M}),
        "# eq. 5's closure constant, used by the campaign's fit of alpha_u (`pipeline run`)",
        _toml_table("[model]", {"earth_pressure_k": SHOCK_EARTH_PRESSURE_K}),
    ])


def _log_options(log: LogPlan) -> dict[str, Any]:
    """The [[logs]] entry, with the delimited-text options README, input contract names."""
    entry: dict[str, Any] = {"name": log.name, "file": log.file}
    if log.style == "semicolon":
        entry.update(delimiter=";", decimal=",", skip_rows=len(_banner(log, "")), units_row=True,
                     sample_rate_hz=log.sample_rate_hz)
    elif log.style == "comma-time":
        entry.update(delimiter=",", decimal=".", skip_rows=0, units_row=False, time_column="time")
    return entry


def _video_toml(plan: RunPlan) -> str:
    """The [video] table (README, input contract): file, nominal fps, markers, depth station, and
    [video.sync] with the LED region and the trigger sensor of the daq log."""
    video, camera = plan.video, plan.video.camera
    trigger = next(s.name for s in plan.sensors if s.kind == "trigger" and s.log == "daq")
    markers = ",\n".join(
        f"  {{ px = [{_toml_value(m['px'][0])}, {_toml_value(m['px'][1])}], "
        f"xz_m = [{_toml_value(m['xz_m'][0])}, {_toml_value(m['xz_m'][1])}] }}"
        for m in camera.markers()
    )
    roi = ", ".join(str(int(n)) for n in camera.led_roi_px)
    return "\n".join([
        "[video]",
        f"file = {_toml_value(video.file)}",
        f"fps = {_toml_value(float(camera.fps_nominal))}",
        "markers = [  # pixel (u, v) -> bed (x, z), m: a painted rectangle and the station line",
        markers + ",",
        "]",
        f"depth_station_x_m = {_toml_value(STATION_X_M)}",
        "",
        "[video.sync]",
        f"led_roi_px = [{roi}]",
        f"trigger_sensor = {_toml_value(trigger)}",
        "",
    ])


def run_toml(plan: RunPlan, seed: int, video: bool = True) -> str:
    """run.toml of a run (README, input contract; shared fields in campaign.toml); with the
    [video] table when ``video`` and the run has one."""
    if plan.barrier_type == "check":
        barrier = {"type": "check"}
        if (plan.index // len(B_OVER_DMAX)) % 2:  # "absent or 0 for a check dam": write both forms
            barrier.update(slit_width_m=0.0, n_slits=0)
        description = "check dam"
    else:
        barrier = {"type": "slit", "slit_width_m": plan.slit_width_m, "n_slits": plan.n_slits}
        description = f"slit dam, b/Dmax = {plan.b_over_dmax:g}, B = {plan.open_fraction:.3g}"
    parts = [
        _toml_table("", {
            "schema": "flume-run/1", "run_id": plan.run_id, "date": plan.date,
            "notes": f"synthetic example run (pipeline.synthetic, seed {seed}): {description}; "
                     "the truth it was generated from is in ../truth.json",
        }).lstrip("\n"),
        _toml_table("[flume]", {"inclination_deg": plan.inclination_deg}),
        _toml_table("[material]", {"solid_fraction": plan.solid_fraction}),
        _toml_table("[barrier]", barrier),
    ]
    parts += [_toml_table("[[logs]]", _log_options(log)) for log in plan.logs]
    for s in plan.sensors:
        parts.append(_toml_table("[[sensors]]", {
            "name": s.name, "kind": s.kind, "log": s.log, "channel": s.channel, "gain": s.gain,
            "offset": s.offset, "unit": s.unit, "height_m": s.height_m, "area_m2": s.area_m2, "x_m": s.x_m,
        }))
    if video and plan.video is not None:
        parts.append(_video_toml(plan))
    return "\n".join(parts)


# --------------------------------------------------------------------------------------------
# Files of a run
# --------------------------------------------------------------------------------------------


def _banner(log: LogPlan, run_id: str) -> list[str]:
    """Logger banner lines of the semicolon text export (``skip_rows`` of the manifest)."""
    return [
        "FlumeLogger export",
        f"run;{run_id}",
        f"log;{log.name}",
    ]


def write_log(path: Path, plan: RunPlan, log: LogPlan, seed: int, noise_scale: float) -> None:
    """Write one DAQ file of a run in its format."""
    sensors = [s for s in plan.sensors if s.log == log.name]
    raw = {s.channel: raw_values(plan, s, seed, noise_scale) for s in sensors}
    units = [s.raw_unit for s in sensors]
    start = plan.gate_time + timedelta(microseconds=round(log.start_s * 1e6))
    dt = 1.0 / log.sample_rate_hz
    if log.format == "tdms":
        channels = {s.channel: (raw[s.channel], {**writers.waveform_properties(dt, start, s.raw_unit),
                                                 "NI_ChannelName": s.channel.rpartition("/")[2]})
                    for s in sensors}
        writers.write_tdms(
            path, channels,
            root_properties={"name": f"{plan.run_id} {log.name}", "Author": "flume lab DAQ",
                             "DateTime": writers._datetime64(start)},
            group_properties={"Barrier": {"description": "barrier face sensors"},
                              "Basal": {"description": f"basal sensors at x = {STATION_X_M} m"},
                              "Sync": {"description": "gate trigger line"}},
            segment_samples=int(log.sample_rate_hz // 5),  # one segment per 0.2 s DAQ read
        )
    elif log.format == "lvm":
        comma = log.style == "v2-comma"
        writers.write_lvm(
            path, raw, units=["Volts" if u == "V" else u for u in units], delta_x_s=dt, start=start,
            decimal="," if comma else ".", x_columns="No" if comma else "One",
            writer_version="2" if comma else "0.92", operator="flume lab",
        )
    elif log.style == "semicolon":
        writers.write_delimited(path, raw, delimiter=";", decimal=",", preamble=_banner(log, plan.run_id), units=units)
    else:
        columns = {"time": (np.arange(log.n_samples) * dt), **raw}
        writers.write_delimited(path, columns, delimiter=",", decimal=".")


def video_renderer(plan: RunPlan, seed: int, video_noise_scale: float = 1.0) -> sv.FrameRenderer:
    """The frame renderer of a run's video (the frames :func:`write_video` writes); random
    stream 6 (appearance) and 6 + frame number (sensor noise); the camera noise times
    ``video_noise_scale``."""
    video = plan.video
    camera = replace(video.camera, noise_dn=video.camera.noise_dn * video_noise_scale)
    return sv.FrameRenderer(video.flow, camera, video.look, barrier_height_m=BARRIER_HEIGHT_M,
                            seed=(seed, plan.index, 6))


def write_video(run_dir: Path, plan: RunPlan, seed: int, video_noise_scale: float = 1.0) -> Path:
    """Write a run's video: ``side.avi`` (MJPG) or ``frames/`` of PNG or TIFF frames.

    The AVI is written by OpenCV's FFMPEG backend from grey frames, at the nominal fps; without
    that backend, OpenCV's own MJPEG writer takes 3-channel frames. PNG frames are 8-bit grey;
    TIFF frames 16-bit grey with deflate compression and the horizontal predictor.
    """
    import cv2  # only the video needs OpenCV

    video, camera = plan.video, plan.video.camera
    renderer = video_renderer(plan, seed, video_noise_scale)
    path = run_dir / video.file
    size = (camera.width_px, camera.height_px)
    if video.source == "avi":
        fourcc = cv2.VideoWriter_fourcc(*"MJPG")
        writer, colour = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, fourcc, camera.fps_nominal, size, False), False
        if not writer.isOpened():  # pragma: no cover - depends on the OpenCV build
            writer, colour = cv2.VideoWriter(str(path), cv2.CAP_OPENCV_MJPEG, fourcc, camera.fps_nominal, size, True), True
        if not writer.isOpened():  # pragma: no cover
            raise RuntimeError(f"OpenCV cannot write an MJPG AVI to {path}")
        try:
            for k in range(camera.n_frames):
                frame = renderer.frame_u8(k)
                writer.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR) if colour else frame)
        finally:
            writer.release()
        return path
    path.mkdir()
    pattern = video.frame_pattern
    params = ([cv2.IMWRITE_TIFF_COMPRESSION, cv2.IMWRITE_TIFF_COMPRESSION_ADOBE_DEFLATE,
               cv2.IMWRITE_TIFF_PREDICTOR, cv2.IMWRITE_TIFF_PREDICTOR_HORIZONTAL]
              if video.source == "tiff" else [])
    for k in range(camera.n_frames):
        frame = renderer.frame_u16(k) if video.source == "tiff" else renderer.frame_u8(k)
        if not cv2.imwrite(str(path / pattern.format(k)), frame, params):  # pragma: no cover
            raise RuntimeError(f"OpenCV could not write {path / pattern.format(k)}")
    return path


def write_run(directory: Path, plan: RunPlan, seed: int, noise_scale: float, video: bool = True,
              video_noise_scale: float = 1.0) -> Path:
    """Write a run folder (run.toml, its logs and, with ``video``, its video) under
    ``directory``; returns the folder."""
    run_dir = directory / plan.run_id
    run_dir.mkdir(parents=True, exist_ok=False)
    (run_dir / "run.toml").write_text(run_toml(plan, seed, video), encoding="utf-8", newline="\n")
    for log in plan.logs:
        write_log(run_dir / log.file, plan, log, seed, noise_scale)
    if video and plan.video is not None:
        write_video(run_dir, plan, seed, video_noise_scale)
    return run_dir


# --------------------------------------------------------------------------------------------
# The campaign
# --------------------------------------------------------------------------------------------


def _check_target(directory: Path) -> list[str]:
    """The entries of a target folder, which must be empty or an earlier example campaign."""
    entries = sorted(p.name for p in directory.iterdir())
    if not entries:
        return entries
    truth_path = directory / "truth.json"
    try:
        earlier = json.loads(truth_path.read_text(encoding="utf-8"))
        is_example = earlier.get("schema") == TRUTH_SCHEMA and earlier.get("generator") == GENERATOR
    except (OSError, ValueError, AttributeError):
        is_example = False
    if not is_example:
        raise ExampleDirectoryError(
            f"{directory} is not empty and is not an earlier example campaign (no truth.json written "
            "by pipeline.synthetic); choose a new or empty folder"
        )
    ours = {"truth.json", "campaign.toml", *earlier.get("runs", {})}
    foreign = [name for name in entries if name not in ours]
    if foreign:
        raise ExampleDirectoryError(
            f"{directory} holds an earlier example campaign but also other files ({', '.join(foreign[:5])}"
            f"{', ...' if len(foreign) > 5 else ''}); move them or choose a new folder"
        )
    return entries


def _clear_earlier_example(directory: Path) -> None:
    """Empty a folder holding an earlier example campaign (checked by :func:`_check_target`)."""
    for name in _check_target(directory):
        path = directory / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()


def write_example_campaign(
    directory: Path,
    seed: int = DEFAULT_SEED,
    noise_scale: float = 1.0,
    runs: list[str] | None = None,
    video: bool = True,
    video_noise_scale: float = 1.0,
    progress: Callable[[str], None] | None = None,
    conditions: Conditions | None = None,
) -> dict[str, Any]:
    """Write the example campaign and its truth.json; return the truth.

    Parameters
    ----------
    directory : Path
        Created if absent. It must be empty or hold an earlier example campaign (recognised by
        its truth.json), which is replaced; anything else is refused.
    seed : int
        The same seed gives byte-identical files.
    noise_scale : float, -
        Multiplies every DAQ sensor's noise; 0 gives noise-free records (the baseline drifts
        stay, as a real sensor's zero offset does).
    runs : list of str, optional
        Only these run ids (each is the same as in the full campaign).
    video : bool
        Write each run's side-view video and its [video] table and truth (the slow part:
        about 1 s of CPU a run); without, the runs have no video.
    video_noise_scale : float, -
        Multiplies the camera's sensor noise (2 DN). Apart from ``noise_scale``: a camera is
        never noise-free (quantisation and MJPG compression stay), and a noise-free video
        trips background models on the MJPG writer's artefacts rather than on the flow.
    progress : callable, optional
        Called with a line of text after each run is written.
    conditions : Conditions, optional
        Harder footage (:func:`pipeline.synthetic.conditions.draw_conditions`: gradual bores,
        deep surge heads, strong deceleration, camera shake, wet or low-contrast flows) for
        every run; recorded in truth.json. Default: the example's.

    Returns
    -------
    dict
        The truth document (also written to ``directory/truth.json``).

    Raises
    ------
    ExampleDirectoryError
        A ``FileExistsError``: the folder holds something else.
    ValueError
        An unknown run id or a negative noise scale.
    """
    if not noise_scale >= 0:
        raise ValueError(f"noise_scale must be >= 0, got {noise_scale!r}")
    if not video_noise_scale >= 0:
        raise ValueError(f"video_noise_scale must be >= 0, got {video_noise_scale!r}")
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ExampleDirectoryError(f"{directory} exists and is not a folder")
    if directory.exists():
        _check_target(directory)
    plans = plan_campaign(seed, runs, conditions)
    if directory.exists():
        _clear_earlier_example(directory)
    directory.mkdir(parents=True, exist_ok=True)
    truth = campaign_truth(plans, seed, noise_scale, video, video_noise_scale, conditions)
    # truth.json first: it marks the folder as an example, so an interrupted write is replaced
    (directory / "truth.json").write_text(json.dumps(truth, indent=2) + "\n", encoding="utf-8", newline="\n")
    (directory / "campaign.toml").write_text(campaign_toml(), encoding="utf-8", newline="\n")
    for i, plan in enumerate(plans):
        write_run(directory, plan, seed, noise_scale, video, video_noise_scale)
        if progress is not None:
            progress(f"{plan.run_id}: written ({i + 1}/{len(plans)})")
    return truth
