"""Footage harder than the example's, with the same exact truth: for testing the video rules.

The example campaign films an abrupt bore (the reflected shock rises over 3 frames), a mild
surge head, a gently decelerating front, a still camera and a dry grey flow on a bright wall.
Real footage varies all of these. :func:`draw_conditions` draws, from a seed, a run's

* **gradual bore**: the shock's rise at the station over ``shock_rise_s`` of 0.05-0.25 s
  (10-50 frames at 200 fps), as a bore spreads or a backwater builds;
* **surge head deeper than its body**: the surge exponent q of 0.3-0.8 (the body behind the
  head falls to 0.79-0.91 of it by twice the peak delay; the example has 0.3);
* **deceleration** of the front of 0.5-4 m/s^2 (the example: 0.5-1.5);
* **slow camera shake** of 0.5-2.5 px at 1-5 Hz (frame 0 unshifted:
  :func:`pipeline.synthetic.video.shake_offsets`);
* **appearance**: a dark, smooth wet flow (``"wet"``), or a flow only 25-35 grey levels darker
  than a dim wall (``"low contrast"``).

The truth is the generator's own (the targets v, h and runup of the run, as for the example);
conditions change how the flow looks and moves, never what is measured.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from pipeline.synthetic.video import Look

#: The appearances :func:`draw_conditions` chooses between.
APPEARANCES = ("wet", "low contrast")


@dataclass(frozen=True)
class Conditions:
    """How a run's flow looks and moves on video (module docstring); the defaults are the
    example campaign's."""

    shock_rise_s: float = 0.015
    surge_exponent: float = 0.3
    deceleration_m_s2: float | None = None  # None: the example's draw, 0.5-1.5 m/s^2
    shake_px: float = 0.0
    shake_hz: float = 0.0
    shake_phase_rad: tuple[float, float] = (0.0, 0.0)
    appearance: str = "example"
    look: Look = field(default_factory=Look)

    def truth(self) -> dict[str, Any]:
        """The conditions as truth.json records them."""
        values = asdict(self)
        values["shake_phase_rad"] = list(self.shake_phase_rad)
        return values


def draw_conditions(seed: int) -> Conditions:
    """Seeded hard conditions (module docstring): the same seed gives the same conditions."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    appearance = APPEARANCES[int(rng.integers(len(APPEARANCES)))]
    if appearance == "wet":  # saturated grains: dark, with little texture between them
        look = Look(material_dn=float(rng.uniform(40.0, 60.0)), grain_contrast_dn=float(rng.uniform(8.0, 14.0)))
    else:  # a dim wall, a flow just darker than it
        backdrop = float(rng.uniform(130.0, 160.0))
        look = Look(backdrop_dn=backdrop, material_dn=backdrop - float(rng.uniform(25.0, 35.0)),
                    grain_contrast_dn=float(rng.uniform(8.0, 12.0)), structure_dn=0.45 * backdrop)
    return Conditions(
        shock_rise_s=float(rng.uniform(0.05, 0.25)),
        surge_exponent=float(rng.uniform(0.3, 0.8)),
        deceleration_m_s2=float(rng.uniform(0.5, 4.0)),
        shake_px=float(rng.uniform(0.5, 2.5)),
        shake_hz=float(rng.uniform(1.0, 5.0)),
        shake_phase_rad=(float(rng.uniform(0, 2 * np.pi)), float(rng.uniform(0, 2 * np.pi))),
        appearance=appearance,
        look=look,
    )
