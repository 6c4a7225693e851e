"""Contact material: elastic constants, restitution, friction, and the contact law they define.

Every sphere and wall of a scene has the one material (walls are treated as flat bodies of the
particles' material). Two normal laws are available:

* ``contact="hertz"``: Hertz normal force ``F = (4/3) E* sqrt(R*) delta^(3/2)`` (Johnson 1985,
  *Contact Mechanics*, eq. 4.23) with the Tsuji et al. (1992, Powder Technol. 71, 239, eq. 8)
  dashpot ``eta_n = alpha sqrt(m* K) delta^(1/4)``, and the Mindlin no-slip tangential spring
  ``k_t = 8 G* sqrt(R* delta)`` (Mindlin 1949; Di Renzo & Di Maio 2004, Chem. Eng. Sci. 59, 525);
* ``contact="linear"``: ``F = k delta + eta_n d(delta)/dt`` with ``eta_n = 2 zeta sqrt(m* k)``
  (Cundall & Strack 1979) and ``k_t = tangential_stiffness_ratio * k``.

The normal force is clipped at zero (no attraction at the end of a damped contact). Because the
clip shortens the contact, the textbook damping formulas (``zeta = -ln e / sqrt(pi^2 + ln^2 e)``
for the linear law, the fitted alpha(e) of Tsuji et al. 1992 for Hertz) no longer give the
requested restitution exactly (Schwager & Poeschel 2007, Phys. Rev. E 75, 051304). So the
dimensionless damping (``zeta`` or ``alpha``) is found by integrating the dimensionless clipped
contact equation and solving ``e(coefficient) = restitution``. For both laws the restitution so
obtained is independent of impact velocity and masses (Hertz: the delta^(1/4) dashpot is what
makes it so, Tsuji et al. 1992).

Stiffness softening: ``softening`` multiplies the stiffness (E for Hertz, k for linear). For
Hertz the contact time grows as ``softening^(-2/5)`` (so does the automatic time step) and the
peak impact force falls as ``softening^(2/5)`` (Johnson 1985, eq. 11.24), e.g. softening = 0.01
gives a 6.3x larger step and 6.3x smaller peak forces; rebound velocities are unchanged.

Rolling resistance (``rolling_friction`` mu_r > 0): the elastic-plastic spring-dashpot model,
"type C" of Ai, Chen, Rotter & Ooi (2011, Powder Technol. 206, 269) written as LAMMPS's
``rolling sds`` writes it (Luding 2008, Granular Matter 10, 235; Wang et al. 2015,
Particuology 23, 49, eq. 31). The rolling velocity of a contact is ``v_r = R* (w_i - w_j) x
n``; a spring ``xi_r += v_r dt`` (kept in the contact plane, as the tangential one) gives
``F_r = -k_roll xi_r - gamma_r v_r``, limited to ``|F_r| <= mu_r F_n`` with the spring reset
to the limit (full mobilisation), and the torque on i is ``R* n x F_r`` (minus that on j).
So the rolling moment is at most ``mu_r R* F_n``: a sphere rolling on a plane decelerates at
``(5/7) mu_r g`` and one on an incline stays put while ``tan(theta) <= mu_r``. The spring is
``k_r = 2.25 k_n mu_r^2 R*^2`` (Ai et al. 2011, eq. 13), the dashpot ``C_r = eta_r 2 sqrt(I_r
k_r)`` with ``I_r = 1 / (1 / (I_i + m_i r_i^2) + 1 / (I_j + m_j r_j^2))`` (eq. 15-16).
With it comes the twisting friction of the contact area against spin about the normal
(Marshall 2009, J. Comput. Phys. 228, 1541; LAMMPS ``twisting marshall``): a spring ``k_t a^2
/ 2`` (a = sqrt(R* delta) the contact radius) limited to ``(2/3) a mu F_n``, plus a dashpot of
``rolling_damping`` of its critical value. It has no coefficient of its own: without it a grain
spinning about a contact normal is not resisted at all, and a deposit keeps its rotational
energy for ever. Because these moments need a spin, they act only where rotation is simulated
(a frictional scene with rotation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

#: Codes of the normal contact law in the kernels' parameter vector.
LINEAR, HERTZ = 0, 1

#: Hertz elastic contact duration coefficient: t_c = C (m*^2 / (R* E*^2 v))^(1/5);
#: C = 2.9432 (15/16)^(2/5) = 2.868 (Johnson 1985, eq. 11.24; the "2.87" of DEM texts).
HERTZ_DURATION_COEFFICIENT = 2.94325 * (15.0 / 16.0) ** 0.4

#: Rolling spring k_r = 2.25 k_n mu_r^2 R*^2 (Ai, Chen, Rotter & Ooi 2011, Powder Technol.
#: 206, 269, eq. 13, after Iwashita & Oda 1998): k_roll = k_r / R*^2 = 2.25 mu_r^2 k_n.
ROLLING_STIFFNESS_FACTOR = 2.25


def _restitution_of(coefficient: float, hertz: bool) -> float:
    """Restitution of the clipped dimensionless contact ``x'' = -max(0, f(x, x'))``.

    Linear: ``f = x + 2 zeta x'``; Hertz: ``f = x^(3/2) + alpha x^(1/4) x'`` (x = overlap
    scaled so that the impact speed is 1). Integrated with classical RK4 at fine steps.
    """
    if coefficient == 0.0:
        return 1.0
    power = 1.5 if hertz else 1.0
    damp_power = 0.25 if hertz else 0.0
    c = coefficient if hertz else 2.0 * coefficient

    def accel(x, u):
        if x <= 0.0:
            return 0.0
        f = x ** power + c * x ** damp_power * u
        return -f if f > 0.0 else 0.0

    h = 5e-4  # RK4; e is then accurate to ~1e-5
    x, u = 0.0, 1.0
    for _ in range(200000):
        k1x, k1u = u, accel(x, u)
        k2x, k2u = u + 0.5 * h * k1u, accel(x + 0.5 * h * k1x, u + 0.5 * h * k1u)
        k3x, k3u = u + 0.5 * h * k2u, accel(x + 0.5 * h * k2x, u + 0.5 * h * k2u)
        k4x, k4u = u + h * k3u, accel(x + h * k3x, u + h * k3u)
        x_new = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
        u_new = u + h / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u)
        if u_new <= 0.0 and (x_new <= 0.0 or accel(x_new, u_new) == 0.0):
            return -u_new  # separated: overlap back to zero, or force-free flight
        x, u = x_new, u_new
    raise RuntimeError("restitution integration did not finish")


@lru_cache(maxsize=64)
def damping_coefficient(restitution: float, contact: str) -> float:
    """Dimensionless damping giving ``restitution`` with the clipped normal force.

    Parameters
    ----------
    restitution : float, -
        Normal coefficient of restitution, in (0, 1].
    contact : {"hertz", "linear"}
        Normal contact law.

    Returns
    -------
    float, -
        ``alpha`` of Tsuji et al. (1992) for Hertz, damping ratio ``zeta`` for linear.
    """
    from scipy.optimize import brentq

    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"restitution must be in (0, 1], got {restitution}")
    if restitution == 1.0:
        return 0.0
    hertz = contact == "hertz"
    log_e = math.log(restitution)
    # textbook (unclipped) value as the bracket's scale: zeta = -ln e / sqrt(pi^2 + ln^2 e)
    guess = -log_e / math.sqrt(math.pi**2 + log_e**2) * (math.sqrt(5.0) if hertz else 1.0)
    hi = max(4.0 * guess, 0.1)
    while _restitution_of(hi, hertz) > restitution:
        hi *= 2.0
        if hi > 1e3:
            raise ValueError(f"restitution {restitution} too small to reach")
    return brentq(lambda c: _restitution_of(c, hertz) - restitution, 0.0, hi, xtol=1e-10)


@dataclass(frozen=True)
class Material:
    """Contact material of a scene (one material for every sphere and wall).

    Parameters
    ----------
    density : float, kg/m^3
        Solid density of the spheres.
    youngs_modulus : float, Pa
        Young's modulus E (Hertz law; with ``poisson_ratio`` gives E* and G*).
    poisson_ratio : float, -
        Poisson's ratio nu.
    restitution : float, -
        Normal coefficient of restitution e in (0, 1]; sets the normal dashpot.
    friction : float, -
        Coulomb friction coefficient mu (sphere-sphere and sphere-wall); 0 disables tangential
        forces, tangential history and rotation.
    contact : {"hertz", "linear"}
        Normal contact law.
    stiffness : float, N/m
        Normal spring constant k of the linear law.
    tangential_stiffness_ratio : float, -
        k_t / k of the linear law (2/7: equal normal and tangential oscillation periods for a
        solid sphere, Schaefer, Dippel & Wolf 1996, J. Phys. I 6, 5; LAMMPS's default).
    tangential_damping : float, -
        eta_t / (eta_n sqrt(k_t / k_n)): 1 uses the normal damping ratio tangentially (Tsuji
        et al. 1992), 0 disables tangential damping.
    damping_rate : float or None, 1/s
        Linear law only: mass-normalised dashpot gamma_n (``eta_n = m* gamma_n``, LAMMPS
        ``gran/hooke``) instead of the one from ``restitution``.
    softening : float, -
        Factor on the stiffness (E or k) to allow larger steps; see the module notes.
    rolling_friction : float, -
        Coefficient of rolling resistance mu_r (sphere-sphere; walls may have their own): the
        rolling torque is limited to ``mu_r R* F_n``. Above 0 the twisting friction of the
        contacts is computed too; 0 (the default) computes neither. See the module notes on
        rolling resistance.
    rolling_stiffness : float or None, N/m
        None: the rolling spring of Ai et al. (2011, eq. 13), ``k_roll = 2.25 mu_r^2 k_n``
        with k_n the contact's normal (secant) stiffness; a number: that constant ``k_roll``
        (LAMMPS ``rolling sds``).
    rolling_damping : float, -
        Rolling dashpot as a fraction eta_r of its critical value (Ai et al. 2011, eq. 15-16;
        0.3 is their recommendation); 0 leaves the elastic-plastic spring undamped (LIGGGHTS
        ``epsd2``).
    """

    density: float
    youngs_modulus: float | None = None
    poisson_ratio: float = 0.3
    restitution: float | None = 0.5
    friction: float = 0.5
    contact: str = "hertz"
    stiffness: float | None = None
    tangential_stiffness_ratio: float = 2.0 / 7.0
    tangential_damping: float = 1.0
    damping_rate: float | None = None
    softening: float = 1.0
    rolling_friction: float = 0.0
    rolling_stiffness: float | None = None
    rolling_damping: float = 0.3
    _damping: float = field(init=False, repr=False, default=0.0)

    def __post_init__(self):
        if self.contact not in ("hertz", "linear"):
            raise ValueError(f"contact must be 'hertz' or 'linear', got {self.contact!r}")
        if self.density <= 0:
            raise ValueError("density must be > 0")
        if self.friction < 0:
            raise ValueError("friction must be >= 0")
        if not 0.0 < self.softening <= 1.0:
            raise ValueError("softening must be in (0, 1]")
        if not self.rolling_friction >= 0:  # NaN fails too
            raise ValueError("rolling_friction must be >= 0")
        if self.rolling_stiffness is not None and not self.rolling_stiffness > 0:
            raise ValueError("rolling_stiffness must be > 0 (N/m), or None for 2.25 mu_r^2 k_n")
        if not 0 <= self.rolling_damping <= 1:
            raise ValueError("rolling_damping must be in [0, 1] (a fraction of critical)")
        if self.contact == "hertz":
            if self.youngs_modulus is None or self.youngs_modulus <= 0:
                raise ValueError("contact='hertz' needs youngs_modulus > 0")
            if not -1.0 < self.poisson_ratio < 0.5:
                raise ValueError("poisson_ratio must be in (-1, 0.5)")
            if self.damping_rate is not None:
                raise ValueError("damping_rate is for contact='linear'; use restitution")
        else:
            if self.stiffness is None or self.stiffness <= 0:
                raise ValueError("contact='linear' needs stiffness > 0 (N/m)")
        if self.damping_rate is None:
            if self.restitution is None:
                raise ValueError("give restitution (or damping_rate for the linear law)")
            object.__setattr__(self, "_damping",
                               damping_coefficient(float(self.restitution), self.contact))
        elif self.damping_rate < 0:
            raise ValueError("damping_rate must be >= 0")

    # -- derived constants -------------------------------------------------------------
    @property
    def effective_modulus(self) -> float:
        """E* = E / (2 (1 - nu^2)) of two bodies of this material (Johnson 1985, eq. 4.22), Pa."""
        return self.softening * self.youngs_modulus / (2.0 * (1.0 - self.poisson_ratio**2))

    @property
    def effective_shear_modulus(self) -> float:
        """G* = E / (4 (2 - nu)(1 + nu)) of two bodies of this material (Mindlin 1949), Pa."""
        nu = self.poisson_ratio
        return self.softening * self.youngs_modulus / (4.0 * (2.0 - nu) * (1.0 + nu))

    @property
    def normal_stiffness(self) -> float:
        """Linear law: softened k, N/m."""
        return self.softening * self.stiffness

    @property
    def damping(self) -> float:
        """Dimensionless dashpot: Tsuji alpha (Hertz) or damping ratio zeta (linear), -."""
        return self._damping

    def kernel_parameters(self) -> np.ndarray:
        """The parameter vector read by :mod:`dem.kernels` (see ``kernels._contact_force``)."""
        if self.contact == "hertz":
            model, k_n, k_t = HERTZ, 4.0 / 3.0 * self.effective_modulus, \
                8.0 * self.effective_shear_modulus
            c = self._damping
        else:
            model, k_n = LINEAR, self.normal_stiffness
            k_t = self.tangential_stiffness_ratio * k_n
            c = 2.0 * self._damping
        rate = self.damping_rate or 0.0
        # rolling spring k_roll = p[8] + p[10] mu_r^2 k_n: a constant, or Ai et al.'s rule
        factor = 0.0 if self.rolling_stiffness is not None else ROLLING_STIFFNESS_FACTOR
        return np.array([model, k_n, k_t, c, rate, self.tangential_damping, self.friction,
                         self.rolling_friction, self.rolling_stiffness or 0.0,
                         self.rolling_damping, factor], dtype=np.float64)

    def rolling_spring(self, k_normal: float, mu_r: float) -> float:
        """k_roll of a contact of normal stiffness ``k_normal`` (N/m) and coefficient ``mu_r``,
        N/m: ``2.25 mu_r^2 k_n`` (Ai et al. 2011, eq. 13, as a force per rolling
        displacement) or the constant ``rolling_stiffness``."""
        if self.rolling_stiffness is not None:
            return self.rolling_stiffness
        return ROLLING_STIFFNESS_FACTOR * mu_r * mu_r * k_normal

    # -- contact laws in plain Python (exact cases, energy bookkeeping, time step) -----------
    def normal_force(self, overlap, r_eff):
        """Elastic normal force at ``overlap``, N (Hertz: (4/3) E* sqrt(R*) delta^(3/2))."""
        overlap = np.maximum(overlap, 0.0)
        if self.contact == "hertz":
            return 4.0 / 3.0 * self.effective_modulus * np.sqrt(r_eff) * overlap**1.5
        return self.normal_stiffness * overlap

    def elastic_energy(self, overlap, r_eff):
        """Energy stored in a normal contact, J (Hertz: (8/15) E* sqrt(R*) delta^(5/2))."""
        overlap = np.maximum(overlap, 0.0)
        if self.contact == "hertz":
            return 8.0 / 15.0 * self.effective_modulus * np.sqrt(r_eff) * overlap**2.5
        return 0.5 * self.normal_stiffness * overlap**2

    def contact_time(self, m_eff: float, r_eff: float, speed: float) -> float:
        """Duration of an elastic binary impact, s.

        Hertz: ``t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)`` (Johnson 1985, eq. 11.24);
        linear: ``t_c = pi sqrt(m*/k)`` (half period of the undamped oscillator).
        """
        if self.contact == "hertz":
            e_star = self.effective_modulus
            return HERTZ_DURATION_COEFFICIENT * (m_eff**2 / (r_eff * e_star**2 * speed)) ** 0.2
        return math.pi * math.sqrt(m_eff / self.normal_stiffness)

    def max_overlap(self, m_eff: float, r_eff: float, speed: float) -> float:
        """Largest overlap of an elastic impact at ``speed``, m (energy balance)."""
        if self.contact == "hertz":
            return (15.0 * m_eff * speed**2
                    / (16.0 * self.effective_modulus * math.sqrt(r_eff))) ** 0.4
        return speed * math.sqrt(m_eff / self.normal_stiffness)
