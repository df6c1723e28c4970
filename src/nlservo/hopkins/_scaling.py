"""Hopkins' scaling construction: every linear trajectory from trajectories 1 and 3.

Because the linear equation is homogeneous, every linear trajectory that turns somewhere
(e' = 0, forwards or backwards in time) is a scaled copy of trajectory 3, continued backwards
in time and mirrored where needed; for ``zeta <= 1`` that is every trajectory: a ray from the
origin through any point meets trajectory 3 where the two trajectories are in the same phase,
and the ratio of the radii is the scale (Hopkins 1964, Section II.A). Computed exactly, with
closed-form trajectories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._lti import AffineFlow
from .._validate import positive as _positive
from ._fig3 import PhasePoint
from ._trajectories import _cross2, _lin_flow, _root_in, _sat_flow, _time_to_level, _TwoWayFlow

__all__ = ["ScalingConstruction", "scaling_construction"]


@dataclass(frozen=True)
class ScalingConstruction:
    """Hopkins' scaling construction: a response from trajectories 1 and 3 alone.

    For a step ``e0`` the saturated motion is trajectory 1 (drawn from ``e_ref``) shifted by
    ``e_ref - e0`` in ``e`` at the same time (Eq. 6 does not contain ``e``). At the dropout
    point a' the linear motion starts; it is trajectory 3 scaled by ``ratio = Oa'/Ob'`` (b' is
    where the ray O-a' meets trajectory 3) and delayed by ``time_shift``:

    ``e(t) = ratio * e_3(t - time_shift)`` after the dropout.

    Attributes
    ----------
    zeta, level, e0, e_ref, dropout : float
        ``dropout`` is where the linear motion starts (the level for the uncompensated
        system, the compensator's dropout point for the compensated one).
    point : PhasePoint
        The dropout point a' (model signs) and its time ``t`` (= the time on trajectory 1;
        Hopkins: 1.6 for e0 = 0.8).
    ray_point : PhasePoint
        b' on trajectory 3 and its time there (Hopkins: T = 0.85). A negative time means
        trajectory 3 continued backwards from its start; a negative ``ratio`` a mirrored copy.
    ratio : float
        ``Oa'/Ob'`` (Hopkins: 0.659), signed.
    time_shift : float
        ``point.t - ray_point.t`` (Hopkins: T_new = T + 0.75).
    """

    zeta: float
    level: float
    e0: float
    e_ref: float
    dropout: float
    point: PhasePoint
    ray_point: PhasePoint
    ratio: float
    time_shift: float
    _sat: AffineFlow = field(repr=False)
    _lin: _TwoWayFlow = field(repr=False)

    def state_at(self, t: float | np.ndarray) -> np.ndarray:
        """``(e, e')`` of the reconstructed response at time(s) ``t >= 0``; shape (len(t), 2)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if np.any(t < 0) or not np.all(np.isfinite(t)):
            raise ValueError("t must be finite and >= 0")
        out = np.empty((t.size, 2))
        early = t < self.point.t
        if np.any(early):
            x1 = self._sat.states([self.e_ref, 0.0], t[early])
            x1[:, 0] -= self.e_ref - self.e0
            out[early] = x1
        if np.any(~early):
            out[~early] = self.ratio * self._lin.states(
                [self.e_ref, 0.0], t[~early] - self.time_shift
            )
        return out

    def e_at(self, t: float | np.ndarray) -> float | np.ndarray:
        """Error of the reconstructed response at time(s) ``t``."""
        e = self.state_at(t)[:, 0]
        return e if np.ndim(t) else float(e[0])


def scaling_construction(
    zeta: float,
    e0: float,
    dropout: float | None = None,
    *,
    level: float = 0.5,
    e_ref: float = 1.0,
) -> ScalingConstruction:
    """Hopkins' scaling construction for a step ``e0``, from trajectories 1 and 3 of ``e_ref``.

    Parameters
    ----------
    zeta : float
        Damping ratio (> 0).
    e0 : float
        The step (> 0).
    dropout : float, optional
        Where the amplifier leaves saturation: the compensator's dropout point in
        ``(0, level]``; default the level (the uncompensated system).
    level : float
        Saturation level (> 0).
    e_ref : float
        Initial error of trajectories 1 and 3 (> 0); Hopkins draws them from 1.0.

    Returns
    -------
    ScalingConstruction

    Raises
    ------
    ValueError
        If a parameter is out of range, or the linear trajectory from the dropout point is not
        a copy of trajectory 3: for ``zeta > 1`` those between (or on) the two eigen-directions
        never turn, whereas trajectory 3 starts at rest.

    Notes
    -----
    The ray is searched first on trajectory 3 as drawn (``0 <= t`` up to its first overshoot,
    Hopkins' case); for a dropout point faster than any point of it (a low dropout of a
    heavily damped servo) trajectory 3 is continued backwards in time, where it lies on the
    other side of the origin, and the scale factor is negative.

    References
    ----------
    Hopkins 1964, Section II.A.1 (steps 1-3 after Fig. 3), Eqs. 5 and 6.

    Examples
    --------
    Hopkins' example, e0 = 0.8 (graphical: dropout (-0.5, 0.285) at 1.6; T = 0.85;
    0.659; T_new = T + 0.75):

    >>> sc = scaling_construction(0.8, 0.8)
    >>> [round(x, 3) for x in (sc.point.edot, sc.point.t, sc.ray_point.t, sc.ratio, sc.time_shift)]
    [-0.286, 1.531, 0.938, 0.68, 0.593]
    """
    zeta = _positive("zeta", zeta)
    e0 = _positive("e0", e0)
    level = _positive("level", level)
    e_ref = _positive("e_ref", e_ref)
    dropout = level if dropout is None else _positive("dropout", dropout)
    if dropout > level:
        raise ValueError(f"dropout must lie in (0, level] = (0, {level}], got {dropout!r}")
    sat, lin = _sat_flow(zeta, level), _TwoWayFlow(_lin_flow(zeta))
    x_ref = np.array([e_ref, 0.0])
    if e0 <= level:
        # never saturates: trajectory 3 scaled by e0 / e_ref from t = 0
        p = PhasePoint(e0, 0.0, 0.0)
        return ScalingConstruction(
            zeta,
            level,
            e0,
            e_ref,
            dropout,
            p,
            PhasePoint(e_ref, 0.0, 0.0),
            e0 / e_ref,
            0.0,
            sat,
            lin,
        )
    shift_e = e_ref - e0
    t_p = _time_to_level(sat, x_ref, dropout + shift_e, "trajectory 1")
    xp = sat.state(x_ref, t_p)
    xp[0] -= shift_e
    p = np.array([dropout, float(xp[1])])

    def cross(t: float) -> float:
        return _cross2(lin.state(x_ref, t), p)

    t_fwd = math.pi / math.sqrt(1.0 - zeta * zeta) if zeta < 1.0 else 60.0 / zeta
    tau = _root_in(cross, 0.0, t_fwd)
    if tau is None:
        # continue trajectory 3 backwards: it turns to e < 0 with e' > 0 (a mirrored copy);
        # the range keeps the fast mode below exp(30)
        lam_fast = zeta + math.sqrt(max(0.0, zeta * zeta - 1.0))
        tau = _root_in(cross, -30.0 / lam_fast, 0.0, n=4000)
        if tau is None:
            raise ValueError(
                "the linear trajectory from this dropout point is not a copy of trajectory 3: "
                f"for an overdamped servo (zeta = {zeta} >= 1) the trajectories between the two "
                "eigen-directions (or on them) never turn (e' never vanishes), while "
                "trajectory 3 starts at rest"
            )
    xb = lin.state(x_ref, tau)
    ratio = float(p @ xb / (xb @ xb))
    return ScalingConstruction(
        zeta=zeta,
        level=level,
        e0=e0,
        e_ref=e_ref,
        dropout=dropout,
        point=PhasePoint(float(p[0]), float(p[1]), t_p),
        ray_point=PhasePoint(float(xb[0]), float(xb[1]), float(tau)),
        ratio=ratio,
        time_shift=t_p - float(tau),
        _sat=sat,
        _lin=lin,
    )
