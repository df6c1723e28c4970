"""What the analog computer's imperfections do to a loop: the pieces the sensitivity studies share.

:func:`lumped_lag` lumps the amplifiers' closed-loop poles into one lag; :func:`max_shifts`
summarises a sensitivity study (the largest shift of each metric per imperfection). The studies
themselves are thesis-specific: :func:`nlservo.hopkins.hopkins_sensitivity` and
:func:`nlservo.ito.ito_sensitivity`.
"""

from __future__ import annotations

import math

import control
import numpy as np

from .._simulate import simulate
from ._amp import OpAmp

__all__ = ["lumped_lag", "max_shifts"]

_METRICS = ("delay_time", "rise_time", "first_entry_time", "settling_time", "overshoot")


def lumped_lag(
    plant: control.TransferFunction, amp: OpAmp, noise_gains: tuple[float, ...], time_scale: float
) -> control.TransferFunction:
    """``plant / (1 + s tau)`` with ``tau = sum(N_k) / (omega_t time_scale)``.

    Each amplifier of noise gain ``N_k`` has a closed-loop pole near ``omega_t / N_k``; for
    frequencies far below, their phase lags add like one lag of the summed time constants.

    Parameters
    ----------
    plant : control.TransferFunction
        Plant in problem time.
    amp : OpAmp
        Amplifier type (finite bandwidth).
    noise_gains : tuple of float
        Noise gain of each amplifier in the loop (each >= 1).
    time_scale : float
        Computer seconds per problem time unit (> 0).

    Returns
    -------
    control.TransferFunction

    References
    ----------
    Ito 1965, Section 2.1 and Fig. 51 (the amplifiers of the loop).

    Examples
    --------
    >>> amp = OpAmp(15000.0, pole_hz=4.4 / 2e-6 / (2 * math.pi * 15000.0))
    >>> G = lumped_lag(control.tf([1.0], [1.0, 1.0]), amp, (2.0,) * 7, time_scale=1e-3)
    >>> round(float(G.den[0][0][0]) * 1e3, 3)          # tau = 14 / (omega_t 1 ms)
    6.364
    """
    if math.isinf(amp.unity_gain_hz):
        return plant
    if time_scale <= 0:
        raise ValueError(f"time_scale must lie in (0, inf), got {time_scale!r}")
    if any(n < 1 for n in noise_gains):
        raise ValueError("noise_gains must each be >= 1")
    tau = float(sum(noise_gains)) / (2 * math.pi * amp.unity_gain_hz * time_scale)
    return plant * control.tf([1.0], [tau, 1.0])


def _k2w() -> OpAmp:
    return OpAmp.from_table1("K2-W", gain="min")


def _metric_dict(m) -> dict[str, float]:
    return {k: float(getattr(m, k)) for k in _METRICS}


def _step(plant, element, r: float, t_end: float):
    """Engine step response of one hardware variant."""

    return simulate(plant, element, r=r, t_end=t_end)


def max_shifts(rows: list[dict], key: str = "case") -> dict[str, dict[str, float]]:
    """Largest ``|metric - ideal metric|`` per imperfection over all cases.

    Parameters
    ----------
    rows : list of dict
        Output of :func:`~nlservo.hopkins.hopkins_sensitivity` or :func:`~nlservo.ito.ito_sensitivity`. Float fields are
        compared directly, array fields (``e_table``) element by element; fields the ideal row
        lacks (``dropout_shift``, ``frequency_at_measured_delta``) are skipped.
    key : str
        Unused for Hopkins' rows (their case is ``(zeta, e0, system)``); for Ito's rows the
        case name field.

    Returns
    -------
    dict
        ``{imperfection: {metric: max |shift|}}``.

    Examples
    --------
    >>> rows = [dict(case="a", imperfection="ideal", f=1.0), dict(case="a", imperfection="x", f=1.5)]
    >>> max_shifts(rows)
    {'x': {'f': 0.5}}
    >>> rows = [dict(case="a", imperfection="ideal", e=np.array([1.0, 0.5])),
    ...         dict(case="a", imperfection="x", e=np.array([1.0, 0.25]))]
    >>> max_shifts(rows)
    {'x': {'e': 0.25}}
    """

    def case_of(r):
        return r.get(key, (r.get("zeta"), r.get("e0"), r.get("system")))

    ideal = {case_of(r): r for r in rows if r["imperfection"] == "ideal"}
    skip = {"zeta", "e0", "system", "imperfection", key}
    out: dict[str, dict[str, float]] = {}
    for r in rows:
        if r["imperfection"] == "ideal":
            continue
        ref = ideal[case_of(r)]
        d = out.setdefault(r["imperfection"], {})
        for k, v in r.items():
            if k in skip or k not in ref:
                continue
            if isinstance(v, np.ndarray):
                if v.size:
                    d[k] = max(d.get(k, 0.0), float(np.max(np.abs(v - ref[k]))))
            elif isinstance(v, float):
                d[k] = max(d.get(k, 0.0), abs(v - ref[k]))
    return out
