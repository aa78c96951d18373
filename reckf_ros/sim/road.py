"""Road grade as a function of the distance travelled.

A :class:`GradeProfile` is a list of knots ``(s_i, G_i)`` (distance m, grade
rise/run). Between two knots the grade follows a raised cosine, so that the
grade and its slope are continuous::

    G(s) = G_i + (G_{i+1} - G_i) (1 - cos(pi u)) / 2,  u = (s - s_i)/(s_{i+1} - s_i)

Before the first knot and after the last the grade is constant. The road
angle is ``theta = atan G`` and the vertical curvature of the road (the path
the vehicle follows; > 0 in a sag, < 0 over a crest) is::

    kappa = d theta / ds = G'(s) / (1 + G^2)

A vehicle at speed v on it turns (pitches) at ``v kappa`` rad/s and has a
normal (centripetal) acceleration ``v^2 kappa`` along the road normal.

Raised-cosine vertical curves of length l for a grade change dG have
``|kappa| <= pi |dG| / (2 l)``; road design uses K = l / (100 dG) of about
30 m per per cent for 80 km/h (crest sight distance), the profiles here
use 25-30 m per per cent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GradeProfile:
    knots: tuple = ((0.0, 0.0),)       # ((s m, grade), ...), s strictly increasing

    def __post_init__(self):
        s = [k[0] for k in self.knots]
        if not s or any(b <= a for a, b in zip(s, s[1:])):
            raise ValueError('grade knots need strictly increasing distances')

    @property
    def flat(self) -> bool:
        return all(g == 0.0 for _, g in self.knots)

    def _segment(self, s: float):
        """(G, G', G'') at distance s."""
        kn = self.knots
        if s <= kn[0][0]:
            return kn[0][1], 0.0, 0.0
        for (s0, g0), (s1, g1) in zip(kn, kn[1:]):
            if s < s1:
                length = s1 - s0
                w = math.pi / length
                u = (s - s0) * w
                dg = 0.5 * (g1 - g0)
                return g0 + dg * (1.0 - math.cos(u)), dg * w * math.sin(u), dg * w * w * math.cos(u)
        return kn[-1][1], 0.0, 0.0

    def grade(self, s: float) -> float:
        """Rise/run at distance s."""
        return self._segment(s)[0]

    def theta_kappa(self, s: float) -> tuple[float, float]:
        """(road angle theta = atan G, its distance derivative kappa = G'/(1 + G^2))."""
        g, dg, _ = self._segment(s)
        return math.atan(g), dg / (1.0 + g * g)

    def dkappa(self, s: float) -> float:
        """d kappa / ds = G''/(1 + G^2) - 2 G G'^2 / (1 + G^2)^2."""
        g, dg, ddg = self._segment(s)
        q = 1.0 + g * g
        return ddg / q - 2.0 * g * dg * dg / (q * q)

    def grades(self, s) -> np.ndarray:
        return np.array([self.grade(float(x)) for x in np.asarray(s, dtype=float)])

    def max_curvature(self) -> float:
        """max |kappa| over the profile (at the middle of each transition)."""
        out = 0.0
        for (s0, g0), (s1, g1) in zip(self.knots, self.knots[1:]):
            if g1 != g0:
                out = max(out, abs(self.theta_kappa(0.5 * (s0 + s1))[1]))
        return out
