"""From a clearance in metres to the field's safe zone ``U(p) <= u_safe``, with a guarantee.

The problem: the planners work with the field, the vehicle needs metres. Taking ``u_safe`` as the field's value
at distance ``d`` out of a face does not give the clearance: the level set cuts inward at edges and corners
(``docs/library-facts.md``), and can even enter a box at a 3-D corner.

The mapping used here makes "safe" imply the metric clearance exactly, for every obstacle type. The field is built
on the obstacles inflated by the clearance ``c`` (``o.inflated(c)``), each of whose terms is at least
``o.inflated(c).least_inside_level()`` at every point within ``c`` of ``o``; each type proves its bound in its module
(``apf/obstacles/``). The scene's field is a sum of non-negative terms, so with
``u_safe = margin * min_o least_inside_level`` and ``margin < 1``, ``U(p) <= u_safe`` puts ``p`` farther than ``c``
from every obstacle. For boxes, the proof: the field is built on the boxes grown by the clearance ``c`` (the
configuration-space obstacles). Inside a grown box every axis factor
``sigma(gamma (p_k - lo_k)) sigma(gamma (hi_k - p_k))`` is at least ``sigma(0) sigma(gamma w_k) = sigma(gamma w_k)/2``
(``w_k`` the grown width), so the grown box's field is at least its corner value
``m_b = beta_b prod_k sigma(gamma_b w_bk) / 2`` everywhere inside it, and the scene's field (a sum of positive
terms) is at least that too. With ``u_safe = margin * min_b m_b`` and ``margin < 1``:

    U(p) <= u_safe   =>   p is outside every grown box   =>   dist(p, every box) > c.

How accurate it is: at a grown box's corner the bound is tight (the safe zone reaches it when ``margin -> 1``,
i.e. clearance ``c`` along each axis, ``c sqrt(d)`` from the box corner). Out of the middle of a face the safe zone
begins ``face_distance(u_safe, beta, gamma)`` beyond the grown face, about ``ln(beta / u_safe - 1) / gamma``:
0.34 m at gamma 6 and 0.21 m at gamma 10 in 3-D (``u_safe`` about beta / 8.9), 0.21 m and 0.12 m in 2-D
(beta / 4.4). So the planners keep between ``c`` and ``c + face excess`` from faces, never less than ``c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from apf.errors import ArgumentError
from apf.field import Field
from apf.obstacles.box import Box
from apf.scene import Scene

__all__ = ["SafeZone", "face_level", "face_distance", "corner_level"]

DEFAULT_MARGIN = 0.9
"""Default ratio of ``u_safe`` to the least grown-box corner value (< 1 keeps the implication strict)."""


def _sigmoid(s: np.ndarray | float) -> np.ndarray | float:
    value: np.ndarray | float = 0.5 * (1.0 + np.tanh(0.5 * np.asarray(s)))
    return value


def face_level(distance: float, beta: float = 1.0, gamma: float = 6.0) -> float:
    """The field of a large box at ``distance`` metres straight out of the middle of a face.

    ``beta * sigma(-gamma * distance)`` (negative distances are inside the box).
    """
    return float(beta * _sigmoid(-gamma * distance))


def face_distance(level: float, beta: float = 1.0, gamma: float = 6.0) -> float:
    """Inverse of :func:`face_level`: the distance out of a large box's face where the field equals ``level``."""
    if not 0 < level < beta:
        raise ArgumentError(f"level must lie in (0, beta={beta}), got {level}")
    return math.log(beta / level - 1.0) / gamma


def corner_level(box: Box) -> float:
    """The least value of the box's field over the closed box: its value at a corner,
    ``beta * prod_k sigma(gamma w_k) / 2``."""
    return box.least_inside_level()


@dataclass(frozen=True)
class SafeZone:
    """The planners' safe zone ``{p : U(p) <= u_safe}`` of a scene, which implies the metric clearance.

    Attributes
    ----------
    field : Field
        The field of the obstacles grown by ``clearance``.
    u_safe : float
        The threshold (dimensionless, same units as ``beta``).
    clearance : float
        The clearance the safe zone guarantees, metres.
    margin : float
        ``u_safe`` as a fraction of the least grown-box corner value.
    """

    field: Field
    u_safe: float
    clearance: float
    margin: float = DEFAULT_MARGIN

    @classmethod
    def from_scene(cls, scene: Scene, clearance: float | None = None, margin: float = DEFAULT_MARGIN) -> SafeZone:
        """Build the safe zone of ``scene`` for ``clearance`` metres (default: the scene's)."""
        if not 0 < margin < 1:
            raise ArgumentError(f"margin must lie in (0, 1), got {margin}")
        c = scene.clearance if clearance is None else float(clearance)
        grown = [o.inflated(c) for o in scene.obstacles]
        field = Field(grown, scene.dimension)
        u_safe = margin * min((o.least_inside_level() for o in grown), default=1.0)
        return cls(field=field, u_safe=u_safe, clearance=c, margin=margin)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the points (``(n, d)``) inside the safe zone."""
        return self.field.values(points) <= self.u_safe

    def face_excess(self) -> np.ndarray:
        """For each box (other types: 0), how far beyond its grown faces (metres) the safe zone begins, on the line
        through the middle of a face, for the box alone (neighbours only push it further out): the conservatism of
        the mapping. The largest over the box's faces is returned.

        Exact: along axis ``k`` through the centre, the box's field is ``beta prod_j F_j`` with ``F_j`` the axis
        factors of ``apf.field``; solving ``beta prod_j F_j = u_safe`` for the ``cosh`` of axis ``k`` gives the
        distance in closed form.
        """
        out = []
        for b in self.field.obstacles:
            if b.kind != "box":
                out.append(0.0)
                continue
            assert isinstance(b, Box)                  # the type registered as "box"
            gh = b.gamma * b.size / 2
            centre = 1.0 / (1.0 + np.exp(-2 * gh) + 2 * np.exp(-gh))       # axis factors at the centre
            excess = 0.0
            for k in range(len(gh)):
                others = b.beta * np.prod(np.delete(centre, k))
                arg = (others / self.u_safe - 1.0 - np.exp(-2 * gh[k])) / (2 * np.exp(-gh[k]))
                if arg > 1.0:
                    excess = max(excess, float(np.arccosh(arg) / b.gamma - b.size[k] / 2))
            out.append(excess)
        return np.array(out)
