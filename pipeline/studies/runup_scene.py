"""The steady-inflow runup scene: eq. 5's assumptions as a DEM scene (docs/dem_studies.md).

The momentum model (reference paper, eqs. 1-5) assumes a continuous, steady, uniform flow of
depth h0 and velocity u0 on a horizontal channel without basal friction, meeting a check dam
(B = 0) or a row of posts with open fraction B, and a shock travelling upstream. The scene:

* **bed**: the plane z = 0, frictionless (the model has no basal friction), horizontal
  (theta = 0, gravity -g z);
* **width**: a lateral periodic slice (y periodic) of one slit period W: one post of width
  (1 - B) W and one slit of b = B W, with b = ``b_over_dmax`` Dmax (default 3, so that the slit
  does not jam: the model assumes free outflow). A check dam is the plane x = x_dam (no post
  geometry) in a slice of four grain columns;
* **inflow**: a conveyor (:meth:`dem.Scene.add_inflow`) upstream of the inlet x = 0 moving at
  u0; grains are free once their centre crosses the inlet. The conveyor holds vertical
  *columns* of touching grains on a triangular lattice with a lateral gap of 2 % of Dmax, so
  the approach flow has no lateral contact network. Why: a jammed (settled) approach packing on
  a frictionless bed is a solid that the conveyor pushes as a whole; in a trial (Fr = 2, settled
  random packing) the dam's deceleration reached the inlet, 40 Dmax upstream, well before any
  shock did, so the incoming flow was not the model's. Columns of touching grains with aligned
  centres feel only vertical contact forces, so they arrive at the approach station exactly as
  they leave the conveyor: depth h_in and velocity u0 = Fr sqrt(g h_in), h_in measured on the
  conveyor with the depth rule of :mod:`pipeline.studies.measure`;
* **grains**: radii uniform in [(1 - spread), 1] Dmax/2 (spread 0.1), Hertz-Mindlin contacts of
  :class:`GrainMaterial` (default frictionless grains: the model's earth-pressure closure
  ``k = 1`` is an isotropic, fluid-like stress; frictional grains on a frictionless bed gave a
  deposit whose depth kept growing as the shock travelled, 2.8 to 3.5 h0 over 40 Dmax at Fr = 2,
  i.e. no steady plateau; ``friction`` sets them);
* **stations** (x from the inlet): a guard bin just downstream of the inlet (the run stops when
  the shock reaches it, before the conveyor can push into the deposit), the approach station
  (h0, u0) 8 Dmax further, the shock station (h1) 20 Dmax downstream of it (the DEM bore is
  some 10-20 Dmax wide, so h1 is read once its midpoint is 10 Dmax past) and a distance
  ``L1 = max(1.2 H_jump h0_nominal, 7 Dmax)`` upstream of the dam face (outside the impact
  hump; H_jump: Faug's check-dam jump, an upper bound of h1/h0 for B > 0), and the face bin,
  2 Dmax deep against the dam (the post's span for a slit dam). Positions are set in reference
  lengths only, so every grain scale of the work-precision study has the same geometry.

Station positions, run length and conveyor length use eq. 5 only to *size* the scene
(``alpha_u_plan``); no measurement depends on them. Everything is in SI units; ``dem`` is
imported when a scene is built (numba is not loaded by importing this module).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from pipeline.physics import G_M_S2

#: Lateral gap between grain columns, as a fraction of Dmax (no lateral contacts at rest).
COLUMN_GAP = 0.02
#: Grain columns across the periodic slice of a check dam (B = 0).
CHECK_DAM_COLUMNS = 4
#: Depth of the face bin along x, in Dmax.
FACE_BIN_DMAX = 2.0
#: Half-width of the station kernels, at least this many Dmax (then a whole number of rows).
KERNEL_HALF_WIDTH_DMAX = 2.0
#: Room kept for a kernel when the stations are placed, in reference Dmax (at least its
#: half-width; 3 covers grain scales up to 1.5).
STATION_ROOM_DMAX = 3.0
#: Spacing of the approach and shock stations, in Dmax.
STATION_SPACING_DMAX = 20.0
#: Record interval as the time a grain at u0 takes to move this many Dmax.
RECORD_DMAX = 0.25
#: Shock speed used to size a run where eq. 5 has none (or a slower one), over u0.
MIN_PLAN_SHOCK_SPEED = 0.02


@dataclass(frozen=True)
class GrainMaterial:
    """Contact material of the grains and the dam (the bed is always frictionless).

    Attributes
    ----------
    density : float, kg/m^3
    youngs_modulus : float, Pa
    poisson_ratio : float, -
    restitution : float, -
    friction : float, -
        Grain-grain and grain-dam Coulomb coefficient (default 0: see the module notes).
    rolling_friction : float, -
        Rolling resistance mu_r of grains and dam (default 0.3, the replicate's; it acts only
        on frictional grains: frictionless ones do not spin).
    """

    density: float = 2500.0
    youngs_modulus: float = 5e7
    poisson_ratio: float = 0.3
    restitution: float = 0.5
    friction: float = 0.0
    rolling_friction: float = 0.3

    def to_dem(self):
        """The :class:`dem.Material` (Hertz-Mindlin)."""
        import dem

        return dem.Material(density=self.density, youngs_modulus=self.youngs_modulus,
                            poisson_ratio=self.poisson_ratio, restitution=self.restitution,
                            friction=self.friction, contact="hertz",
                            rolling_friction=self.rolling_friction)


@dataclass(frozen=True)
class RunupSpec:
    """One runup test: plain data (picklable), so a sweep can ship it to a worker.

    Attributes
    ----------
    froude : float, -
        Set Froude number u0 / sqrt(g h_in) of the inflow (the measured one is reported).
    B : float, -
        Open fraction, in [0, 1); 0 is a check dam.
    h0_over_dmax : float, -
        Nominal inflow depth in reference Dmax: columns of ``round(h0_over_dmax / (grain_scale
        (1 - spread/2)))`` grains.
    b_over_dmax : float, -
        Slit width b in reference Dmax (slit dams only).
    d_max_m : float, m
        Reference largest grain diameter; every length of the geometry is set in it.
    grain_scale : float, -
        Grains are ``grain_scale`` times the reference size, the geometry is not (the
        coarse-graining levels of the work-precision study).
    spread : float, -
        Radii uniform in [(1 - spread), 1] Dmax/2.
    material : GrainMaterial
    seed : int
        Seed of the radii and of the column offsets.
    alpha_u_plan : float, -
        alpha_u of eq. 5 used only to size the run (shock speed); not a measurement input.
    duration_margin : float, -
        Planned duration = margin x (front travel + shock travel to the guard at the planned
        speed); the guard stops the run earlier when the shock arrives.
    max_duration_s : float, s
        Cap of the planned duration (and so of the conveyor length).
    duration_s : float or None, s
        Fixed duration (the work-precision runs); None: the planned one.
    stop_on_guard : bool
        Stop when the shock reaches the guard bin.
    dt_fraction : float or None, -
        Time step as a fraction of the scene's contact time; None: dem's automatic 1/50.
    record_every_s : float or None, s
        Record interval of the stations; None: the time a grain at u0 takes to move
        ``RECORD_DMAX`` reference Dmax.
    threads : int
        Numba threads of the run.
    """

    froude: float
    B: float = 0.0
    h0_over_dmax: float = 3.0
    b_over_dmax: float = 3.0
    d_max_m: float = 0.01
    grain_scale: float = 1.0
    spread: float = 0.1
    material: GrainMaterial = field(default_factory=GrainMaterial)
    seed: int = 0
    alpha_u_plan: float = 0.25
    duration_margin: float = 1.5
    max_duration_s: float = 5.0
    duration_s: float | None = None
    stop_on_guard: bool = True
    dt_fraction: float | None = None
    record_every_s: float | None = None
    threads: int = 1

    def __post_init__(self):
        checks = [
            ("froude", self.froude > 0 and math.isfinite(self.froude), "a finite number > 0"),
            ("B", 0.0 <= self.B < 1.0, "in [0, 1)"),
            ("h0_over_dmax", self.h0_over_dmax > 0, "> 0"),
            ("b_over_dmax", self.b_over_dmax > 0, "> 0"),
            ("d_max_m", self.d_max_m > 0, "> 0"),
            ("grain_scale", self.grain_scale > 0, "> 0"),
            ("spread", 0.0 <= self.spread < 1.0, "in [0, 1)"),
            ("duration_margin", self.duration_margin >= 1.0, ">= 1"),
            ("max_duration_s", self.max_duration_s > 0, "> 0"),
            ("dt_fraction", self.dt_fraction is None or 0 < self.dt_fraction <= 1, "in (0, 1]"),
        ]
        bad = [f"{name} must be {what}, got {getattr(self, name)!r}"
               for name, ok, what in checks if not ok]
        if bad:
            raise ValueError("; ".join(bad))

    def to_dict(self) -> dict:
        """Plain nested dict (JSON-able)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> RunupSpec:
        """Inverse of :meth:`to_dict`."""
        data = dict(data)
        if isinstance(data.get("material"), dict):
            data["material"] = GrainMaterial(**data["material"])
        return cls(**data)

    def with_(self, **changes) -> RunupSpec:
        """A copy with some fields changed."""
        return replace(self, **changes)


@dataclass(frozen=True)
class Stations:
    """Where and how the scene is measured (x from the inlet, m).

    Attributes
    ----------
    names : tuple of str
        ``("guard", "approach", "shock")``: the kernel stations, in the order of ``x``.
    x : (3,) float, m
        Station centres.
    half_width : float, m
        Half-width of the triangular (hat) kernel of every station: a whole number of lattice
        rows, so that the kernel sums of the inflow lattice are exact (the hat function is a
        partition of unity on a lattice whose spacing divides its half-width).
    x_dam : float, m
        Upstream face of the dam (plane or post).
    face_bin : tuple of float
        ``(x_lo, x_hi, y_lo, y_hi)`` of the face bin, m (y: the post's span; the whole width
        for a check dam).
    width : float, m
        Periodic width W (one slit period).
    """

    names: tuple
    x: np.ndarray
    half_width: float
    x_dam: float
    face_bin: tuple
    width: float


@dataclass
class RunupScene:
    """A built runup scene and what its measurement needs.

    Attributes
    ----------
    scene : dem.Scene
    spec : RunupSpec
    stations : Stations
    d_max : float, m
        Largest grain diameter of this scene (reference Dmax times grain_scale).
    h_in, m_in, phi_in : float
        Inflow depth (m, centroid rule), solid volume per bed area (m) and solid fraction of
        the conveyor packing.
    u_in : float, m/s
        Conveyor velocity.
    b_over_dmax : float, -
        Slit width over this scene's Dmax (0 for a check dam).
    duration : float, s
        Planned (or fixed) duration of the run.
    record_every : float, s
    dam_walls : list of str
        Walls whose x-force is the load on the dam.
    h_plan, shock_speed_plan : float
        eq. 5's h1 (m) and shock speed (m/s) at ``alpha_u_plan``: sizing only.
    """

    scene: object
    spec: RunupSpec
    stations: Stations
    d_max: float
    h_in: float
    m_in: float
    phi_in: float
    u_in: float
    b_over_dmax: float
    duration: float
    record_every: float
    dam_walls: list
    h_plan: float
    shock_speed_plan: float

    @property
    def n_spheres(self) -> int:
        return self.scene.n_spheres


def column_lattice(x_hi: float, length: float, width: float, d_max: float, layers: int,
                   spread: float, rng: np.random.Generator):
    """Columns of touching grains on a triangular lattice, filling ``[x_hi - length, x_hi)``.

    Parameters
    ----------
    x_hi : float, m
        Downstream end (every centre is below it).
    length, width : float, m
        Extent along x; periodic width along y (a whole number of columns fits it).
    d_max : float, m
        Largest diameter.
    layers : int
        Grains per column.
    spread : float, -
        Radii uniform in [(1 - spread), 1] d_max/2.
    rng : numpy.random.Generator

    Returns
    -------
    x : (n, 3) float, m
    radius : (n,) float, m
    row_spacing : float, m
        Distance between lattice rows along x.
    """
    per_row = max(1, int(width // ((1.0 + COLUMN_GAP) * d_max)))
    pitch = width / per_row  # >= (1 + gap) Dmax: neighbouring columns never touch
    row_spacing = pitch * math.sqrt(3.0) / 2.0
    rows = max(1, int(length // row_spacing))
    i, j = np.meshgrid(np.arange(rows), np.arange(per_row), indexing="ij")
    cx = x_hi - (i.ravel() + 0.5) * row_spacing
    cy = (j.ravel() + 0.5 * (i.ravel() % 2)) * pitch
    n_col = cx.size
    radius = 0.5 * d_max * (1.0 - spread * rng.random((n_col, layers)))
    # each grain rests on the one below: z = sum of the diameters below + its radius
    z = np.cumsum(2.0 * radius, axis=1) - radius
    x = np.stack([np.repeat(cx, layers), np.repeat(cy, layers), z.ravel()], axis=1)
    return x, radius.ravel(), row_spacing


def centroid_depth(z: np.ndarray, volume: np.ndarray) -> float:
    """Depth of a uniform column with the same solid centroid: h = 2 sum(V z) / sum(V), m."""
    total = float(volume.sum())
    return 2.0 * float(volume @ z) / total if total > 0 else 0.0


def _plan(spec: RunupSpec, h_in: float, u_in: float, x_dam: float, x_guard: float):
    """eq. 5's h1 and shock speed at ``alpha_u_plan`` and the planned duration (sizing only)."""
    from pipeline.analytical import solve_momentum

    sol = solve_momentum(spec.froude, spec.B, spec.alpha_u_plan)
    speed = float(sol.shock_speed_over_u0)
    if not math.isfinite(speed) or speed < MIN_PLAN_SHOCK_SPEED:
        speed = MIN_PLAN_SHOCK_SPEED
    h_plan = float(sol.H) * h_in if math.isfinite(float(sol.H)) else float("nan")
    travel = x_dam / u_in + (x_dam - x_guard) / (speed * u_in)
    duration = min(spec.duration_margin * travel, spec.max_duration_s)
    return h_plan, speed * u_in, duration


def build_runup_scene(spec: RunupSpec) -> RunupScene:
    """Build the scene of ``spec`` (module notes): conveyor, bed, dam, periodic slice, stations.

    Returns
    -------
    RunupScene
    """
    import dem
    from pipeline.analytical import solve_momentum

    d_ref = spec.d_max_m
    d = d_ref * spec.grain_scale
    mean_diameter = d * (1.0 - spec.spread / 2.0)
    layers = max(1, int(round(spec.h0_over_dmax * d_ref / mean_diameter)))
    if spec.B > 0:
        width = spec.b_over_dmax * d_ref / spec.B
    else:
        width = CHECK_DAM_COLUMNS * (1.0 + COLUMN_GAP) * d_ref
    rng = np.random.default_rng(spec.seed)

    # the conveyor's own depth and solid content, measured on a sample of the lattice
    sample, sample_r, row = column_lattice(0.0, 20 * d_ref, width, d, layers, spec.spread,
                                           np.random.default_rng(spec.seed + 1))
    volume = 4.0 / 3.0 * math.pi * sample_r**3
    h_in = centroid_depth(sample[:, 2], volume)
    rows = max(1, int((20 * d_ref) // row))  # as column_lattice counts them
    m_in = float(volume.sum()) / (rows * row * width)
    u_in = spec.froude * math.sqrt(G_M_S2 * h_in)

    # stations (x from the inlet), kernels a whole number of rows wide; positions in reference
    # lengths only (nominal depth, a nominal kernel), so every grain scale has the same geometry
    half = math.ceil(KERNEL_HALF_WIDTH_DMAX * d_ref / row) * row
    room = max(STATION_ROOM_DMAX * d_ref, half)
    h_jump = float(solve_momentum(spec.froude, 0.0, 0.0).H) * spec.h0_over_dmax * d_ref
    x_guard = room + d_ref
    x_approach = x_guard + 2.0 * room + 2.0 * d_ref
    x_shock = x_approach + max(STATION_SPACING_DMAX * d_ref, 2.0 * room)
    x_dam = x_shock + max(1.2 * h_jump, room + 4.0 * d_ref)

    h_plan, speed_plan, duration = _plan(spec, h_in, u_in, x_dam, x_guard)
    if spec.duration_s is not None:
        duration = float(spec.duration_s)
    record = spec.record_every_s or RECORD_DMAX * d_ref / u_in

    scene = dem.Scene(spec.material.to_dem(), gravity=(0.0, 0.0, -G_M_S2))
    conveyor = u_in * duration + 2.0 * half
    x, radius, _ = column_lattice(0.0, conveyor, width, d, layers, spec.spread, rng)
    scene.add_inflow(x, radius, (u_in, 0.0, 0.0), release_x=0.0)
    scene.add_plane(point=(0, 0, 0), normal=(0, 0, 1), name="bed", friction=0.0)
    height = 2.0 * max(h_jump, (1.0 + spec.froude**2 / 2.0) * h_in) + 10.0 * d_ref
    if spec.B > 0:
        y_lo, y_hi = 0.5 * spec.B * width, width - 0.5 * spec.B * width
        scene.add_box(lo=(x_dam, y_lo, -d_ref), hi=(x_dam + d_ref, y_hi, height), name="post")
        dam_walls = ["post"]
    else:
        y_lo, y_hi = 0.0, width
        scene.add_plane(point=(x_dam, 0, 0), normal=(-1, 0, 0), name="dam")
        dam_walls = ["dam"]
    scene.set_periodic(y=(0.0, width))

    stations = Stations(names=("guard", "approach", "shock"),
                        x=np.array([x_guard, x_approach, x_shock]), half_width=half,
                        x_dam=x_dam, face_bin=(x_dam - FACE_BIN_DMAX * d_ref, x_dam, y_lo, y_hi),
                        width=width)
    return RunupScene(scene=scene, spec=spec, stations=stations, d_max=d, h_in=h_in, m_in=m_in,
                      phi_in=m_in / h_in, u_in=u_in,
                      b_over_dmax=(spec.b_over_dmax / spec.grain_scale) if spec.B > 0 else 0.0,
                      duration=duration, record_every=record, dam_walls=dam_walls,
                      h_plan=h_plan, shock_speed_plan=speed_plan)
