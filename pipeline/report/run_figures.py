"""Per-run figures: sensor time histories (raw and filtered, arrival and peak marked), F'(t), the
pressure profile at F'_peak, and the video tracks with the velocity fit.

The filtered series, arrival, peaks and F'(t) are the reduction's (``/reduced`` of the run file:
its stored series, times and per-sensor cutoffs, filtered again with the reduction's own
:func:`pipeline.reduce.signal.lowpass`); a run without ``/reduced`` shows raw records only.
Long records are thinned for plotting to a min/max envelope (:func:`envelope`), which keeps
every peak visible.
"""
from __future__ import annotations

import numpy as np

from pipeline.report.inputs import RunInputs
from pipeline.report.style import SENSOR_COLOURS, WIDTH_IN

#: Largest number of points of one plotted line (a min/max envelope above it).
MAX_POINTS = 2000
#: Window of the impact zoom around the arrival, s.
ZOOM_BEFORE_S, ZOOM_AFTER_S = 0.03, 0.25
BARRIER_KINDS = ("barrier_pressure", "barrier_force")
BASAL_KINDS = ("basal_normal", "pore_pressure")


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """A line of at most ``max_points`` points keeping each bin's minimum and maximum.

    Parameters
    ----------
    t, y : ndarray
        Times and values of one record.
    max_points : int

    Returns
    -------
    t, y : ndarray
    """
    n = len(t)
    if n <= max_points:
        return t, y
    bins = max_points // 2
    edges = np.linspace(0, n, bins + 1).astype(int)
    starts = edges[:-1]
    with np.errstate(all="ignore"):
        lo = np.fmin.reduceat(y, starts)
        hi = np.fmax.reduceat(y, starts)
    tt = np.repeat(t[starts], 2)
    yy = np.column_stack([lo, hi]).ravel()
    return tt, yy


def number(values: dict | None, key: str) -> float:
    try:
        value = float((values or {}).get(key, np.nan))
    except (TypeError, ValueError):
        return np.nan
    return value


def filtered_channels(run: RunInputs) -> dict[str, np.ndarray]:
    """Barrier sensors low-passed as the reduction did (its cutoffs), by sensor name.

    Empty when the run is not reduced; a sensor the filter cannot take is left out.
    """
    if run.reduced is None or run.run is None:
        return {}
    from pipeline.reduce.signal import fill_nan, lowpass

    sensors = (run.reduced.get("details") or {}).get("barrier_sensors", {}) if isinstance(
        run.reduced.get("details"), dict) else {}
    out = {}
    for name, info in sensors.items():
        channel = run.run.channels.get(name)
        cutoff = info.get("cutoff_hz") if isinstance(info, dict) else None
        if channel is None or channel.sample_rate_hz is None or not cutoff:
            continue
        try:
            values, _ = fill_nan(channel.t, channel.values)
            out[name] = lowpass(values, channel.sample_rate_hz, float(cutoff))
        except ValueError:
            continue
    return out


def barrier_channels(run: RunInputs):
    channels = [c for c in run.run.channels.values() if c.kind in BARRIER_KINDS]
    return sorted(channels, key=lambda c: float(c.meta.get("height_m", np.inf)))


def _plot_pressures(ax, run: RunInputs, filtered: dict[str, np.ndarray], zoom: bool) -> None:
    reduced = run.reduced
    t_a = number(reduced, "arrival_time_s")
    for i, channel in enumerate(barrier_channels(run)):
        colour = SENSOR_COLOURS[i % len(SENSOR_COLOURS)]
        t, y = channel.t, channel.values / 1e3
        if zoom and np.isfinite(t_a):
            keep = (t >= t_a - ZOOM_BEFORE_S) & (t <= t_a + ZOOM_AFTER_S)
            t, y = t[keep], y[keep]
            f = filtered.get(channel.name)
            f = None if f is None else f[keep] / 1e3
        else:
            f = filtered.get(channel.name)
            f = None if f is None else f / 1e3
        height = channel.meta.get("height_m")
        label = channel.name + (f" (z = {1e3 * float(height):.0f} mm)" if height is not None else "")
        ax.plot(*envelope(t, y), color=colour, lw=0.5, alpha=0.45 if f is not None else 0.9,
                label=f"{label} raw")
        if f is not None:
            ax.plot(*envelope(t, f), color=colour, lw=1.2, label=f"{channel.name} filtered")
    if np.isfinite(t_a):
        ax.axvline(t_a, color="k", ls="--", lw=0.9, label=f"arrival {t_a:.4f} s")
    t_p, p_p = number(reduced, "p_peak_time_s"), number(reduced, "p_peak_pa")
    if np.isfinite(t_p) and np.isfinite(p_p):
        ax.plot([t_p], [p_p / 1e3], "kv", ms=7, label=f"P_peak {p_p / 1e3:.3g} kPa")
    ax.set_xlabel("time after trigger t (s)")
    ax.set_ylabel("barrier pressure p (kPa)")


def _plot_force(ax, run: RunInputs) -> None:
    series = run.series
    if "time_s" not in series or "force_per_width_n_per_m" not in series:
        ax.text(0.5, 0.5, "F'(t) not available: run not reduced", transform=ax.transAxes, ha="center", color="0.4")
    else:
        ax.plot(*envelope(series["time_s"], series["force_per_width_n_per_m"]), color="#0072B2", lw=1,
                label="F'(t), integrated profile")
        t_f, f = number(run.reduced, "f_peak_time_s"), number(run.reduced, "f_peak_n_per_m")
        if np.isfinite(t_f) and np.isfinite(f):
            ax.plot([t_f], [f], "kv", ms=7, label=f"F'_peak {f:.4g} N/m")
        static = number(run.reduced, "static_f_n_per_m")
        if np.isfinite(static):
            ax.axhline(static, color="0.4", ls=":", lw=1, label=f"static {static:.3g} N/m")
        ax.legend(loc="upper right")
    ax.set_xlabel("time after trigger t (s)")
    ax.set_ylabel("force per unit width F' (N/m)")


def _plot_profile(ax, run: RunInputs, filtered: dict[str, np.ndarray]) -> None:
    t_f = number(run.reduced, "f_peak_time_s")
    channels = barrier_channels(run)
    heights = [c.meta.get("height_m") for c in channels]
    if not np.isfinite(t_f) or not channels or any(h is None for h in heights):
        why = "no F'_peak (run not reduced)" if not np.isfinite(t_f) else "no barrier sensors with heights"
        ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", color="0.4")
    else:
        values = [float(np.interp(t_f, c.t, filtered.get(c.name, c.values))) / 1e3 for c in channels]
        z = 1e3 * np.asarray(heights, dtype=float)
        ax.plot(values, z, "o-", color="#D55E00", label=f"sensors at t = {t_f:.4f} s")
        face = run.run.tracks.get("face_height_m")
        t_video = run.run.tracks.get("t_s")
        if face is not None and t_video is not None and len(t_video):
            eta = float(np.interp(t_f, t_video, face))
            if np.isfinite(eta):
                ax.axhline(1e3 * eta, color="#009E73", ls="--", lw=1, label=f"video face height {1e3 * eta:.0f} mm")
        height = (run.run.manifest.get("barrier") or {}).get("height_m")
        if height:
            ax.axhline(1e3 * float(height), color="k", lw=1, label="barrier crest")
        ax.set_xlim(left=min(0.0, min(values)))
        # room above the crest for the legend (upper right), so it covers no line
        ax.set_ylim(0, 1.45e3 * float(height) if height else None)
        ax.legend(loc="upper right")
    ax.set_xlabel("pressure at F'_peak p (kPa)")
    ax.set_ylabel("height on the face z (mm)")


def _plot_basal(ax, run: RunInputs) -> None:
    channels = [c for c in run.run.channels.values() if c.kind in BASAL_KINDS]
    for i, channel in enumerate(channels):
        ax.plot(*envelope(channel.t, channel.values / 1e3), color=SENSOR_COLOURS[(i + 4) % len(SENSOR_COLOURS)],
                lw=0.8, label=f"{channel.name} ({channel.kind.replace('_', ' ')})")
    if channels:
        ax.legend(loc="upper right")
    else:
        ax.text(0.5, 0.5, "no basal sensors", transform=ax.transAxes, ha="center", color="0.4")
    ax.set_xlabel("time after trigger t (s)")
    ax.set_ylabel("basal stress (kPa)")


def _fixed_figure(height_in: float, **margins):
    """A figure with fixed margins: per-run figures are many and alike, and a constrained
    layout cost about a third of each one's drawing time for the same look."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(WIDTH_IN, height_in))
    fig.subplots_adjust(**{"left": 0.07, "right": 0.98, **margins})
    return fig


def sensors_figure(run: RunInputs):
    """Sensor time histories, F'(t) and the profile at F'_peak of one run (3 x 2 panels).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _fixed_figure(9.0, bottom=0.055, top=0.965, hspace=0.42, wspace=0.2)
    axes = fig.subplots(3, 2)
    filtered = filtered_channels(run)
    _plot_pressures(axes[0, 0], run, filtered, zoom=False)
    axes[0, 0].set_title("(a) barrier sensors, whole record")
    axes[0, 0].legend(loc="upper right", fontsize=6, ncol=2)
    _plot_pressures(axes[0, 1], run, filtered, zoom=True)
    axes[0, 1].set_title("(b) frontal impact (zoom on the arrival)")
    _plot_force(axes[1, 0], run)
    axes[1, 0].set_title("(c) force per unit width")
    _plot_profile(axes[1, 1], run, filtered)
    axes[1, 1].set_title("(d) pressure profile at F'_peak")
    _plot_basal(axes[2, 0], run)
    axes[2, 0].set_title("(e) basal normal stress and pore pressure")
    triggers = [c for c in run.run.channels.values() if c.kind == "trigger"]
    for channel in triggers:
        axes[2, 1].plot(*envelope(channel.t, channel.values), lw=0.8, label=channel.name)
    axes[2, 1].set_title("(f) trigger (t = 0 at the gate opening)")
    axes[2, 1].set_xlabel("time after trigger t (s)")
    axes[2, 1].set_ylabel("trigger (V)")
    if triggers:
        axes[2, 1].legend(loc="upper right")
    return fig


def video_figure(run: RunInputs):
    """Video tracks of one run: front with the velocity fit, depth at the station, face height.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _fixed_figure(3.6, bottom=0.14, top=0.91, wspace=0.3)
    ax_front, ax_depth, ax_face = fig.subplots(1, 3)
    tracks, video = run.run.tracks, run.run.attrs.get("video") or {}
    m = video.get("measurements", {}) if isinstance(video, dict) else {}
    t = tracks.get("t_s")
    if t is None or not len(t):
        for ax in (ax_front, ax_depth, ax_face):
            ax.text(0.5, 0.5, "no video tracks", transform=ax.transAxes, ha="center", color="0.4")
        return fig
    x_b = number(video, "x_barrier_m")
    ax_front.plot(t, tracks.get("front_x_m", np.full_like(t, np.nan)), ".", ms=2, color="#0072B2", label="front x_f")
    window = m.get("fit_window_s") or [np.nan, np.nan]
    v, t_i = number(m, "velocity_m_s"), number(m, "impact_time_s")
    if all(np.isfinite(window)):
        ax_front.axvspan(*window, color="#E69F00", alpha=0.25, lw=0, label="fit window")
    if np.isfinite(v) and np.isfinite(t_i) and np.isfinite(x_b):
        tt = np.array([window[0] if np.isfinite(window[0]) else t_i - 0.2, t_i])
        ax_front.plot(tt, x_b + v * (tt - t_i), "k-", lw=1.2, label=f"tangent at impact, v = {v:.3g} m/s")
        ax_front.plot([t_i], [x_b], "kv", ms=6, label=f"impact {t_i:.3f} s")
    if np.isfinite(x_b):
        ax_front.axhline(x_b, color="0.3", ls="--", lw=0.8, label="barrier face")
    ax_front.set_xlabel("time after trigger t (s)")
    ax_front.set_ylabel("front position x_f (m)")
    ax_front.set_title("(a) front and velocity fit")
    ax_front.legend(loc="lower right", fontsize=6)

    ax_depth.plot(t, 1e3 * tracks.get("depth_station_m", np.full_like(t, np.nan)), ".", ms=2, color="#009E73",
                  label="depth at the station")
    for key, label in (("depth_m", "h (approach)"), ("shock_depth_m", "h1 (behind shock)")):
        value = number(m, key)
        if np.isfinite(value):
            ax_depth.axhline(1e3 * value, color="0.3", ls=":" if key == "depth_m" else "--", lw=0.9,
                             label=f"{label} {1e3 * value:.1f} mm")
    shock_t = number(m, "shock_arrival_s")
    if np.isfinite(shock_t):
        ax_depth.axvline(shock_t, color="#CC79A7", lw=0.9, label="shock arrival")
    levels = [1e3 * v for v in (number(m, "depth_m"), number(m, "shock_depth_m")) if np.isfinite(v)]
    depth = 1e3 * tracks.get("depth_station_m", np.full_like(t, np.nan))
    top = max(levels + ([float(np.nanmax(depth))] if np.isfinite(depth).any() else []), default=np.nan)
    if np.isfinite(top) and top > 0:
        ax_depth.set_ylim(0, 1.6 * top)  # the legend (upper left) above the data and the h, h1 lines
    ax_depth.set_xlabel("time after trigger t (s)")
    ax_depth.set_ylabel("flow depth at the station h (mm)")
    ax_depth.set_title("(b) depth at the station")
    ax_depth.legend(loc="upper left", fontsize=6)

    ax_face.plot(t, 1e3 * tracks.get("face_height_m", np.full_like(t, np.nan)), ".", ms=2, color="#D55E00",
                 label="height at the face")
    runup, t_r = number(m, "runup_m"), number(m, "runup_time_s")
    if np.isfinite(runup):
        ax_face.plot([t_r], [1e3 * runup], "kv", ms=6, label=f"runup {1e3 * runup:.1f} mm")
    ax_face.set_xlabel("time after trigger t (s)")
    ax_face.set_ylabel("material height at the face (mm)")
    ax_face.set_title("(c) runup at the barrier face")
    ax_face.legend(loc="upper left", fontsize=6)
    return fig
