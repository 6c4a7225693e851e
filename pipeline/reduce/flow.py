"""Flow quantities of a run: v, h, runup and shock depth (video or ``[reduce]`` overrides), bulk
density, Froude number, open fraction B and relative post spacing b/Dmax.

Numerics on plain values: the manifest and the video measurements come in as dicts,
numbers go out; no file is opened. Definitions: README, Reduction.

* v, h, runup, shock depth h1 and their standard uncertainties: the video measurements stored
  by ingest (``video.measurements``: ``velocity_m_s``/``velocity_u``, ``depth_m``/``depth_u``,
  ``runup_m``/``runup_u``, ``shock_depth_m``/``shock_depth_u``; :mod:`pipeline.video.measure`
  states how each is measured), unless ``[reduce] velocity_m_s`` or ``depth_m`` override them.
  An override is recorded as such (``velocity_source = "override"``) and carries the standard
  uncertainty ``[reduce] velocity_m_s_u`` / ``depth_m_u`` when given, else 0 (taken as exact).
* rho = ``[material] bulk_density_kg_m3`` when given (uncertainty ``bulk_density_kg_m3_u``,
  else 0), else Cs rho_s + (1 - Cs) rho_f (README, input contract) with uncertainty 0: the
  nominal densities are taken as exact.
* Fr = v / sqrt(g h cos theta), g = :data:`pipeline.physics.G_M_S2`; B = n_slits b / w;
  b/Dmax = b / Dmax; both 0 for a check dam (README, Reduction).
* h = 0 or v = 0 (override or video) cannot give coefficients: :class:`InputError` naming the
  field, for that run only. No video and no override: v, h stay NaN (the run keeps the ingest
  flag ``no_video``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from pipeline.errors import InputError
from pipeline.physics import mixture_density

#: Gravitational acceleration, m/s^2 (README, Reduction).

NAN = float("nan")


@dataclass
class Measured:
    """A value with its standard uncertainty and where it came from (``video``, ``override``,
    ``manifest``, ``mixture`` or ``""`` when absent)."""

    value: float = NAN
    u: float = NAN
    source: str = ""

    @property
    def known(self) -> bool:
        return math.isfinite(self.value)


@dataclass
class FlowQuantities:
    """The flow side of a run's reduction (SI units)."""

    barrier_type: str = ""
    inclination_deg: float = NAN
    solid_fraction: float = NAN
    open_fraction: float = NAN  # B
    b_over_dmax: float = NAN
    barrier_height_m: float = NAN
    density: Measured = field(default_factory=Measured)
    velocity: Measured = field(default_factory=Measured)
    depth: Measured = field(default_factory=Measured)
    runup: Measured = field(default_factory=Measured)
    shock_depth: Measured = field(default_factory=Measured)
    impact_time_s: float = NAN
    flags: list[str] = field(default_factory=list)


def _number(value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return NAN
    return out


def bulk_density(material: dict[str, Any]) -> Measured:
    """rho, kg/m^3: the measured bulk density, else Cs rho_s + (1 - Cs) rho_f (README, input contract)."""
    measured = _number(material.get("bulk_density_kg_m3"))
    if math.isfinite(measured):
        u = _number(material.get("bulk_density_kg_m3_u", 0.0))
        return Measured(measured, u if math.isfinite(u) else 0.0, "manifest")
    cs = _number(material.get("solid_fraction"))
    rho_s = _number(material.get("solid_density_kg_m3"))
    rho_f = _number(material.get("fluid_density_kg_m3"))
    value = mixture_density(cs, rho_s, rho_f)
    return Measured(value, 0.0 if math.isfinite(value) else NAN, "mixture" if math.isfinite(value) else "")


def barrier_geometry(manifest: dict[str, Any]) -> tuple[str, float, float]:
    """(barrier type, B = n_slits b / w, b/Dmax); 0 and 0 for a check dam (README, Reduction)."""
    barrier = manifest.get("barrier", {})
    kind = str(barrier.get("type", ""))
    b = _number(barrier.get("slit_width_m", 0.0))
    n_slits = _number(barrier.get("n_slits", 0))
    width = _number(manifest.get("flume", {}).get("width_m"))
    d_max = _number(manifest.get("material", {}).get("d_max_m"))
    if kind == "check" or not b > 0 or not n_slits > 0:
        return kind, 0.0, 0.0
    open_fraction = n_slits * b / width if width > 0 else NAN
    return kind, open_fraction, (b / d_max if d_max > 0 else NAN)


def _video_value(measurements: dict[str, Any], key: str, u_key: str) -> Measured:
    value = _number(measurements.get(key))
    if not math.isfinite(value):
        return Measured()
    u = _number(measurements.get(u_key))
    return Measured(value, u if math.isfinite(u) else NAN, "video")


def flow_quantities(manifest: dict[str, Any], video: dict[str, Any] | None, *, file: str = "run.toml") -> FlowQuantities:
    """v, h, runup, shock depth, rho, Fr inputs and the barrier geometry of a run.

    Parameters
    ----------
    manifest : dict
        The merged run manifest (README, input contract).
    video : dict or None
        The run's stored video summary (``{"measurements": {...}, ...}``), None without video.
    file : str
        The manifest as the user knows it, for error messages.

    Returns
    -------
    FlowQuantities

    Raises
    ------
    InputError
        v = 0 or h = 0 (or negative), from an override or the video, naming the field.
    """
    out = FlowQuantities()
    flume, material = manifest.get("flume", {}), manifest.get("material", {})
    out.inclination_deg = _number(flume.get("inclination_deg"))
    out.solid_fraction = _number(material.get("solid_fraction"))
    out.barrier_type, out.open_fraction, out.b_over_dmax = barrier_geometry(manifest)
    out.barrier_height_m = _number(manifest.get("barrier", {}).get("height_m"))
    out.density = bulk_density(material)

    measurements = (video or {}).get("measurements", {}) or {}
    overrides = manifest.get("reduce", {}) or {}
    out.velocity = _video_value(measurements, "velocity_m_s", "velocity_u")
    out.depth = _video_value(measurements, "depth_m", "depth_u")
    out.runup = _video_value(measurements, "runup_m", "runup_u")
    out.shock_depth = _video_value(measurements, "shock_depth_m", "shock_depth_u")
    out.impact_time_s = _number(measurements.get("impact_time_s"))
    video_field = {"velocity": "video.measurements.velocity_m_s", "depth": "video.measurements.depth_m"}
    for name, key in (("velocity", "velocity_m_s"), ("depth", "depth_m")):
        if key in overrides:
            value = _number(overrides[key])
            u = _number(overrides.get(f"{key}_u", 0.0))
            setattr(out, name, Measured(value, u if math.isfinite(u) else 0.0, "override"))
            where, shown = f"reduce.{key}", file
        else:
            where, shown = video_field[name], f"{file} (video analysis stored by ingest)"
        measured: Measured = getattr(out, name)
        if measured.known and not measured.value > 0:
            raise InputError(shown, where, f"{name} {measured.value:g} {'m/s' if name == 'velocity' else 'm'} "
                             "cannot give alpha1, alpha2 or Fr (must be > 0)")
    if out.runup.known and not out.runup.value >= 0:
        out.runup = Measured()
    if out.shock_depth.known and not out.shock_depth.value > 0:
        out.shock_depth = Measured()
    if not out.velocity.known:
        out.flags.append("no_velocity")
    if not out.depth.known:
        out.flags.append("no_depth")
    return out
