"""The reference paper's published numbers, written once, each with where the paper gives it.

The reference paper is *Impact dynamics of debris flow against slit dam* (README). Every module
that compares with it, or states one of its numbers in a caption, a verdict or a column note,
imports the value from here and formats its text from it (:func:`percent`), so a number and its
text cannot disagree. Physics constants (g) are in :mod:`pipeline.physics`.
"""
from __future__ import annotations

#: Largest relative deviation of the momentum approach (eq. 5) from the paper's DEM runs, as a
#: fraction (section 2.2: "< 15.6 %"). The band of the predicted-against-measured runup figure
#: and the within/outside verdicts of ``pipeline dem sweep``.
DEVIATION = 0.156

#: b/Dmax band limits of Fig. 3(b) (section 3.3): up to BAND_LOW_MAX the slit size has minimal
#: influence on alpha2 (the slits act as a check dam, b/Dmax = 0, which is in this band); from
#: BAND_HIGH_MIN on alpha2 stays constant.
BAND_LOW_MAX = 1.8
BAND_HIGH_MIN = 3.6
#: The critical relative post spacing b/Dmax (section 3.3): where alpha2 stops falling.
CRITICAL_B_OVER_DMAX = BAND_HIGH_MIN

#: The drop of alpha2 from the low to the high b/Dmax band, by solid fraction Cs, as a
#: (min, max) fraction (section 3.3: "~23 %" for Cs = 0.4, read as 23 +- 3 %; "30-40 %" for
#: Cs = 0.6).
ALPHA2_DROP = {0.4: (0.20, 0.26), 0.6: (0.30, 0.40)}


def percent(fraction: float) -> str:
    """A fraction as the paper writes it in percent, without the sign: 0.156 -> ``"15.6"``."""
    return f"{100.0 * fraction:.4g}"


#: :data:`DEVIATION` as text, e.g. for captions ("within 15.6 %").
DEVIATION_PERCENT = percent(DEVIATION)
