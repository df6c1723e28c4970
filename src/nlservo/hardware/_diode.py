"""Diode-law models of the analog computer's limiters (Ito Figs. 7, 8, 14; Hopkins Fig. 5).

The corners of a diode limiter are soft because a junction diode conducts by the exponential
law ``i = I_s (exp(v_j / (n V_T)) - 1)`` with a series resistance, not as an ideal switch.
Every characteristic here solves the circuit's node equation exactly (Lambert-W diode
currents, safeguarded Newton on a monotone equation), and reduces to the ideal piecewise-linear
element as ``n V_T``, the series resistances and ``1/A0`` go to zero.

Component values
----------------
The circuit diagrams (Ito Figs. 7, 8, 10, 11, 14; Hopkins Fig. 5) are lost in the OCR; the text
fixes the function of each circuit (six diodes and no auxiliary amplifier for the saturation
element, conversion to a dead zone "with the addition of an adding amplifier", a zener setting
the on-off output height). The topologies below are the standard ones of the period (Johnson
1963, Philbrick's application manual, Ito's references 1-3): a biased shunt-diode limiter
feeding the summing junction of the next amplifier, and a biased-diode feedback limiter.
Assumed values, each realistic for the period:

* diode: silicon small-signal junction, ``I_s = 2.52 nA``, ``n = 1.752``, ``r_s = 0.568 ohm``
  (the widely used 1N914/1N4148 model); germanium point-contact diodes of the time had larger
  ``I_s`` and ``r_s`` and hence softer corners;
* 100 kilohm computing resistors (Ito's Fig. 51 uses 100 k and 500 k);
* bias taken from a stiff divider on the +-300 V supply through a 1 kilohm potentiometer, whose
  Thevenin resistance is at most 250 ohm.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.special import wrightomega

from .._elements import Relay, Saturation
from .._validate import nonnegative, positive
from ._amp import OpAmp

__all__ = ["Diode", "DiodeLimiter", "DeadZoneLimiter", "FeedbackLimiter"]


#: calibrated biases, per limiter (type and every parameter): the trim is a pure function of
#: them, so a limiter built again (the same element in another cell or circuit) reuses it
_CALIBRATED: dict = {}
#: recent evaluations on arrays, per limiter (its bias included) and input array
_EVALUATED: OrderedDict = OrderedDict()
_EVALUATED_MAX = 32
_EVALUATED_MIN_SIZE = 64  # scalars and short arrays are cheaper to solve than to key


def _params(obj) -> tuple:
    """The limiter's type and constructor parameters (hashable: frozen dataclasses)."""
    return (type(obj),) + tuple(getattr(obj, f.name) for f in fields(obj) if f.init)


def _memo_call(obj, x):
    """``obj._output(x)``, remembered for arrays: the same limiter (bias included) on the same
    input values gives the same output, so a repeated tabulation is read back (a copy)."""
    x = np.asarray(x, dtype=float)
    if x.size < _EVALUATED_MIN_SIZE:
        return obj._output(x)
    key = (_params(obj), obj.bias, x.shape, x.tobytes())
    hit = _EVALUATED.get(key)
    if hit is None:
        hit = np.asarray(obj._output(x), dtype=float).copy()
        _EVALUATED[key] = hit
        if len(_EVALUATED) > _EVALUATED_MAX:
            _EVALUATED.popitem(last=False)
    else:
        _EVALUATED.move_to_end(key)
    return hit.copy()


_K_OVER_Q = 1.380649e-23 / 1.602176634e-19  # V/K


@dataclass(frozen=True)
class Diode:
    """Junction diode: the exponential law with emission coefficient and series resistance.

    ``v = n V_T ln(1 + i / I_s) + i r_s``,  ``V_T = k T / q``.

    Parameters
    ----------
    saturation_current : float
        ``I_s`` in amperes (> 0). Default 2.52 nA (silicon small-signal diode; assumption).
    emission : float
        Emission coefficient ``n`` (> 0). Default 1.752.
    series_resistance : float
        Ohmic series resistance ``r_s`` (>= 0). Default 0.568 ohm.
    temperature : float
        Junction temperature in kelvin (> 0). Default 300.15 K.

    References
    ----------
    Ito 1965, Section 2.3.1 ("a lack of sharpness at the corners of the input-output
    characteristic").

    Examples
    --------
    >>> d = Diode()
    >>> round(d.voltage(1e-3), 3)                  # forward drop at 1 mA
    0.585
    >>> round(float(d.current(d.voltage(1e-3))) * 1e3, 9)
    1.0
    """

    saturation_current: float = 2.52e-9
    emission: float = 1.752
    series_resistance: float = 0.568
    temperature: float = 300.15

    def __post_init__(self) -> None:
        positive("saturation_current", self.saturation_current)
        positive("emission", self.emission)
        nonnegative("series_resistance", self.series_resistance)
        positive("temperature", self.temperature)

    @property
    def nvt(self) -> float:
        """``n V_T`` in volts."""
        return self.emission * _K_OVER_Q * self.temperature

    def voltage(self, i: float | np.ndarray) -> float | np.ndarray:
        """Terminal voltage at current ``i`` (``i > -I_s``)."""
        i = np.asarray(i, dtype=float)
        if np.any(i <= -self.saturation_current):
            raise ValueError(f"i must exceed -saturation_current = {-self.saturation_current!r}")
        v = self.nvt * np.log1p(i / self.saturation_current) + i * self.series_resistance
        return v if v.ndim else float(v)

    def current(self, v: float | np.ndarray, extra_resistance: float = 0.0) -> float | np.ndarray:
        """Current through the diode in series with ``extra_resistance`` at total voltage ``v``.

        Exact: with ``R = r_s + extra_resistance > 0``,
        ``i = (n V_T / R) omega(ln(I_s R / n V_T) + (v + I_s R) / n V_T) - I_s``,
        where ``omega`` is the Wright omega function (``W(exp(x))``).
        """
        if type(v) is float and self.series_resistance + float(extra_resistance) > 0.0:
            # a Python float (an integrator's right-hand side): the same operations below
            # without the 0-d array round trip (wrightomega's real loop, as np.real gives)
            R = self.series_resistance + float(extra_resistance)
            Is, nvt = self.saturation_current, self.nvt
            arg = math.log(Is * R / nvt) + (v + Is * R) / nvt
            return float((nvt / R) * float(wrightomega(arg)) - Is)
        v = np.asarray(v, dtype=float)
        R = self.series_resistance + float(extra_resistance)
        Is, nvt = self.saturation_current, self.nvt
        if R <= 0.0:
            out = Is * np.expm1(np.minimum(v / nvt, 700.0))
        else:
            arg = math.log(Is * R / nvt) + (v + Is * R) / nvt
            out = (nvt / R) * np.real(wrightomega(arg)) - Is
        return out if out.ndim else float(out)

    def conductance(self, i: float | np.ndarray, extra_resistance: float = 0.0) -> np.ndarray:
        """Incremental conductance ``di/dv`` at current ``i`` (with ``extra_resistance``)."""
        i = np.asarray(i, dtype=float)
        R = self.series_resistance + float(extra_resistance)
        r_j = self.nvt / np.maximum(i + self.saturation_current, 1e-300)
        return 1.0 / (R + r_j)

    def scaled(self, factor: float) -> Diode:
        """The same diode with ``n V_T`` and ``r_s`` multiplied by ``factor`` (the ideal limit
        is ``factor -> 0``)."""
        factor = positive("factor", factor)
        return Diode(
            saturation_current=self.saturation_current,
            emission=self.emission * factor,
            series_resistance=self.series_resistance * factor,
            temperature=self.temperature,
        )


def _solve_monotone(f, df, lo, hi, iters: int = 200, tol: float = 1e-13, fdf=None):
    """Root of an increasing function on [lo, hi] (arrays), safeguarded Newton + bisection.

    ``fdf(x) -> (f(x), df(x))``, if given, evaluates both at once (the diode currents that
    ``f`` and ``df`` share computed once; the same values)."""
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    x = 0.5 * (lo + hi)
    for _ in range(iters):
        if fdf is None:
            fx = f(x)
        else:
            fx, dfx = fdf(x)
        neg = fx < 0
        lo = np.where(neg, x, lo)
        hi = np.where(neg, hi, x)
        step = fx / (df(x) if fdf is None else dfx)
        xn = x - step
        bad = ~((xn > lo) & (xn < hi)) | ~np.isfinite(xn)
        xn = np.where(bad, 0.5 * (lo + hi), xn)
        scale = np.maximum(np.abs(xn), 1.0)
        done = np.all((np.abs(xn - x) <= tol * scale) | (hi - lo <= tol * scale))
        x = xn
        if done:
            break
    return x


@dataclass(frozen=True)
class DiodeLimiter:
    """Saturation element of Ito's Fig. 7: a biased shunt-diode limiter, no auxiliary amplifier.

    The input ``x`` drives the node ``v`` through ``R_s``; the node feeds the summing junction
    of the following amplifier through ``R_L`` (output ``(R_f / R_L) v``, sign restored), and
    two diodes clamp it to the bias voltages ``+-E`` through the bias resistance ``r_b``:

    ``(x - v)/R_s - v/R_L - i_D(v - E; r_b) + i_D(-E - v; r_b) = 0``.

    The ideal element is ``Saturation(level, slope)`` with ``R_f = slope (R_s + R_L)`` and
    ``E = level R_L / R_f``. With ``calibrate=True`` the bias is trimmed so that the output at
    twice the corner input equals ``level``, as the operator trims the clipping level on the
    oscilloscope (Ito 3.6.2).

    Parameters
    ----------
    level : float
        Clipping level of the output, volts (> 0).
    slope : float
        Slope of the linear part (> 0).
    diode : Diode
        The clamp diodes.
    input_resistance, load_resistance : float
        ``R_s`` and ``R_L`` in ohms (> 0). Default 100 kilohm each.
    bias_resistance : float
        ``r_b`` in ohms (>= 0). Default 250 ohm.
    calibrate : bool
        Trim the bias as described above (default True).

    References
    ----------
    Ito 1965, Section 2.3.1, Figs. 7 and 9.

    Examples
    --------
    >>> lim = DiodeLimiter(level=25.0)
    >>> y = lim([0.0, 10.0, 50.0])
    >>> [round(float(v), 3) for v in y]
    [0.0, 10.0, 25.0]
    >>> round(lim.corner_width(), 2)               # input volts from 90 % to 10 % slope
    1.25
    """

    level: float
    slope: float = 1.0
    diode: Diode = field(default_factory=Diode)
    input_resistance: float = 1e5
    load_resistance: float = 1e5
    bias_resistance: float = 250.0
    calibrate: bool = True
    bias: float = field(init=False)

    def __post_init__(self) -> None:
        positive("level", self.level)
        positive("slope", self.slope)
        positive("input_resistance", self.input_resistance)
        positive("load_resistance", self.load_resistance)
        nonnegative("bias_resistance", self.bias_resistance)
        e0 = self.level * self.load_resistance / self.feedback_resistance
        object.__setattr__(self, "bias", e0)
        hit = _CALIBRATED.get(_params(self)) if self.calibrate else None
        if hit is not None:  # the same limiter trimmed before: the same bias
            object.__setattr__(self, "bias", hit)
        elif self.calibrate:
            x_cal = 2.0 * self.level / self.slope
            lo, hi = e0 - 5.0 - 10 * self.diode.nvt, e0 + 0.1

            def g(E):
                object.__setattr__(self, "bias", float(E))
                return float(self(x_cal)) - self.level

            E = lo
            for _ in range(200):  # bisection: output increases with the bias
                mid = 0.5 * (lo + hi)
                if g(mid) < 0:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-13 * max(1.0, abs(e0)):
                    break
            E = 0.5 * (lo + hi)
            object.__setattr__(self, "bias", float(E))
            _CALIBRATED[_params(self)] = self.bias

    @property
    def feedback_resistance(self) -> float:
        """``R_f = slope (R_s + R_L)`` of the following amplifier."""
        return self.slope * (self.input_resistance + self.load_resistance)

    @property
    def thevenin_resistance(self) -> float:
        """``R_s || R_L``, the source resistance seen by the clamp diodes."""
        return 1.0 / (1.0 / self.input_resistance + 1.0 / self.load_resistance)

    def node_voltage(self, x: float | np.ndarray) -> np.ndarray:
        """Exact solution ``v(x)`` of the node equation."""
        x = np.asarray(x, dtype=float)
        Rs, RL, rb, E = self.input_resistance, self.load_resistance, self.bias_resistance, self.bias
        d = self.diode
        vth = x * RL / (Rs + RL)

        def f(v):  # decreasing in v; return -f to make it increasing
            return -((x - v) / Rs - v / RL - d.current(v - E, rb) + d.current(-E - v, rb))

        def df(v):
            i1 = d.current(v - E, rb)
            i2 = d.current(-E - v, rb)
            return 1.0 / Rs + 1.0 / RL + d.conductance(i1, rb) + d.conductance(i2, rb)

        def fdf(v):  # f and df sharing the two currents
            i1 = d.current(v - E, rb)
            i2 = d.current(-E - v, rb)
            fv = -((x - v) / Rs - v / RL - i1 + i2)
            return fv, 1.0 / Rs + 1.0 / RL + d.conductance(i1, rb) + d.conductance(i2, rb)

        lo = np.minimum(0.0, vth)
        hi = np.maximum(0.0, vth)
        return _solve_monotone(f, df, lo, hi, fdf=fdf)

    def __call__(self, x: float | np.ndarray) -> float | np.ndarray:
        """Output voltage (sign restored) for input ``x``."""
        return _memo_call(self, x)

    def _output(self, x: float | np.ndarray) -> float | np.ndarray:
        """Output voltage for input ``x`` (volts)."""
        y = self.feedback_resistance / self.load_resistance * self.node_voltage(x)
        return y if np.ndim(y) else float(y)

    def residual_slope(self) -> float:
        """Slope far beyond the corner relative to the linear slope, ``r/(R_th + r)``."""
        r = self.bias_resistance + self.diode.series_resistance
        return r / (self.thevenin_resistance + r)

    def corner_width(self, upper: float = 0.9, lower: float = 0.1) -> float:
        """Input range (volts) over which the slope falls from ``upper`` to ``lower`` of the
        linear slope, from the diode law (closed form, one clamp conducting).

        With ``r = r_b + r_s``, ``R = R_th`` and the junction resistance ``r_j = nV_T/(i+I_s)``
        the relative slope is ``(r + r_j)/(R + r + r_j)``; it equals ``sigma`` at
        ``i = nV_T / (R sigma/(1 - sigma) - r) - I_s`` and the input there is
        ``x = (R_s + R_L)/R_L [E + i (R + r) + nV_T ln(1 + i/I_s)]``.
        """
        if not (0.0 < lower < upper < 1.0):
            raise ValueError(f"need 0 < lower < upper < 1, got lower={lower!r}, upper={upper!r}")
        r = self.bias_resistance + self.diode.series_resistance
        R = self.thevenin_resistance
        if r >= R * lower / (1.0 - lower):
            raise ValueError(
                f"the residual slope {self.residual_slope():.3g} never falls to lower={lower!r}"
            )
        x = [self._x_at_relative_slope(s, r, R) for s in (upper, lower)]
        return x[1] - x[0]

    def _x_at_relative_slope(self, sigma: float, r: float, R: float) -> float:
        d = self.diode
        i = d.nvt / (R * sigma / (1.0 - sigma) - r) - d.saturation_current
        i = max(i, 0.0)
        vth = self.bias + i * (R + r) + d.nvt * math.log1p(i / d.saturation_current)
        return vth * (self.input_resistance + self.load_resistance) / self.load_resistance

    def ideal(self):
        """The ideal element, ``nlservo.Saturation(level, slope)``."""

        return Saturation(self.level, self.slope)


@dataclass(frozen=True)
class DeadZoneLimiter:
    """Dead zone of Ito's Fig. 8: an adding amplifier forms ``slope (x - L(x))``.

    ``L`` is the unit-slope :class:`DiodeLimiter` clipping at ``width``; the difference is zero
    inside ``|x| < width`` and has the slope ``slope`` outside, with the same soft corners.

    Parameters
    ----------
    width : float
        Half-width of the dead zone, volts (> 0).
    slope : float
        Slope outside the dead zone (> 0).
    limiter : DiodeLimiter, optional
        The saturation element; default ``DiodeLimiter(width)``.

    References
    ----------
    Ito 1965, Section 2.3.1, Figs. 8 and 9.

    Examples
    --------
    >>> dz = DeadZoneLimiter(width=10.0)
    >>> [round(float(v), 1) for v in dz([0.0, 5.0, 30.0])]
    [0.0, 0.0, 19.9]
    """

    width: float
    slope: float = 1.0
    limiter: DiodeLimiter | None = None

    def __post_init__(self) -> None:
        positive("width", self.width)
        positive("slope", self.slope)
        if self.limiter is None:
            object.__setattr__(self, "limiter", DiodeLimiter(self.width))
        elif abs(self.limiter.slope - 1.0) > 1e-12:
            raise ValueError(f"limiter.slope must be 1.0, got {self.limiter.slope!r}")

    def __call__(self, x: float | np.ndarray) -> float | np.ndarray:
        """Output voltage for input ``x``."""
        x = np.asarray(x, dtype=float)
        y = self.slope * (x - np.asarray(self.limiter(x)))
        return y if y.ndim else float(y)


@dataclass(frozen=True)
class FeedbackLimiter:
    """Biased-diode feedback limiter: an amplifier whose feedback diodes conduct past ``level``.

    Summing junction at ``v_- = -y/A0``; input resistor ``R_i``, feedback resistor
    ``R_f = slope R_i`` (``slope=None``: no feedback resistor, the on-off element of Ito
    Fig. 14 with a zener pair), and two diodes biased at ``E`` from the output to the junction:

    ``(x - v_-)/R_i + (y - v_-)/R_f + i_D(y - v_- - E) - i_D(-(y - v_-) - E) = 0``.

    The returned output is ``-y`` (sign restored by the following inverter). The ideal element
    is ``Saturation(level, slope)`` (or, for ``slope=None``, the on-off ``Relay(level)``).
    This is the limiter of Hopkins' Fig. 5 (the hysteresis compensator drives it) and, with a
    zener pair, the on-off element of Ito's Fig. 14.

    Parameters
    ----------
    level : float
        Output limit, volts (> 0).
    slope : float or None
        ``R_f / R_i`` (> 0), or None for the on-off element.
    amp : OpAmp
        The amplifier (finite gain rounds the on-off element's switching).
    diode : Diode
        Feedback diodes (for the zener pair: its forward diode law, bias = zener voltage).
    input_resistance : float
        ``R_i`` in ohms (> 0).
    bias_resistance : float
        Series resistance of the bias network, ohms (>= 0).
    calibrate : bool
        Trim the bias so that the output at the calibration input equals ``level``
        (at ``2 level/slope``, or at ``level/A0 + 1 V`` for the on-off element).

    References
    ----------
    Hopkins 1964, Section II.B.1, Figs. 5 and 6b; Ito 1965, Section 2.3.3, Fig. 14.

    Examples
    --------
    >>> fl = FeedbackLimiter(level=25.0, slope=1.0)
    >>> [round(float(v), 3) + 0.0 for v in fl([0.0, 10.0, -50.0])]
    [0.0, 10.0, -25.0]
    >>> relay = FeedbackLimiter(level=10.0, slope=None, amp=OpAmp(dc_gain=15000.0))
    >>> round(float(relay(1.0)), 3)              # calibrated at 1 V of overdrive
    10.0
    >>> round(float(relay(0.1)), 2)              # the zener knee: less current, lower level
    9.89
    """

    level: float
    slope: float | None = 1.0
    amp: OpAmp = field(default_factory=OpAmp.ideal)
    diode: Diode = field(default_factory=Diode)
    input_resistance: float = 1e5
    bias_resistance: float = 250.0
    calibrate: bool = True
    bias: float = field(init=False)

    def __post_init__(self) -> None:
        positive("level", self.level)
        if self.slope is not None:
            positive("slope", self.slope)
        elif self.amp.is_ideal and self.diode.nvt == 0:
            raise ValueError("slope=None needs a finite amp gain or a real diode")
        positive("input_resistance", self.input_resistance)
        nonnegative("bias_resistance", self.bias_resistance)
        object.__setattr__(self, "bias", float(self.level))
        hit = _CALIBRATED.get(_params(self)) if self.calibrate else None
        if hit is not None:  # the same limiter trimmed before: the same bias
            object.__setattr__(self, "bias", hit)
        elif self.calibrate:
            if self.slope is not None:
                x_cal = 2.0 * self.level / self.slope
            else:
                a0 = self.amp.dc_gain
                x_cal = (self.level / a0 if math.isfinite(a0) else 0.0) + 1.0
            lo, hi = self.level - 5.0 - 10 * self.diode.nvt, self.level + 0.1
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                object.__setattr__(self, "bias", float(mid))
                if float(self(x_cal)) < self.level:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-13 * max(1.0, self.level):
                    break
            object.__setattr__(self, "bias", float(0.5 * (lo + hi)))
            _CALIBRATED[_params(self)] = self.bias

    def __call__(self, x: float | np.ndarray) -> float | np.ndarray:
        """Output voltage (sign restored) for input ``x``."""
        return _memo_call(self, x)

    def _output(self, x: float | np.ndarray) -> float | np.ndarray:
        """Output voltage (sign restored) for input ``x``."""
        x = np.asarray(x, dtype=float)
        Ri, rb, E = self.input_resistance, self.bias_resistance, self.bias
        a0 = self.amp.dc_gain
        inv_a = 0.0 if math.isinf(a0) else 1.0 / a0
        g_f = 0.0 if self.slope is None else 1.0 / (self.slope * Ri)
        d = self.diode

        def w_of(y):
            return y * (1.0 + inv_a)

        def f(y):  # increasing in y
            w = w_of(y)
            return (x + y * inv_a) / Ri + w * g_f + d.current(w - E, rb) - d.current(-w - E, rb)

        def df(y):
            w = w_of(y)
            i1 = d.current(w - E, rb)
            i2 = d.current(-w - E, rb)
            return inv_a / Ri + (1 + inv_a) * (g_f + d.conductance(i1, rb) + d.conductance(i2, rb))

        # bounds: the clamp only reduces |y|; and the clamp alone caps |y|
        cap = E + float(d.voltage(np.max(np.abs(x)) / Ri + 1e-12)) + (np.max(np.abs(x)) / Ri) * rb
        cap = cap + 1.0
        denom = inv_a / Ri + (1 + inv_a) * g_f
        ylin = np.where(denom > 0, np.abs(x) / Ri / np.maximum(denom, 1e-300), np.inf)
        bound = np.minimum(ylin, cap)
        lo = np.where(x > 0, -bound, 0.0)
        hi = np.where(x > 0, 0.0, bound)

        def fdf(y):  # f and df sharing the two currents
            w = w_of(y)
            i1 = d.current(w - E, rb)
            i2 = d.current(-w - E, rb)
            fy = (x + y * inv_a) / Ri + w * g_f + i1 - i2
            dfy = inv_a / Ri + (1 + inv_a) * (g_f + d.conductance(i1, rb) + d.conductance(i2, rb))
            return fy, dfy

        y = _solve_monotone(f, df, lo, hi, fdf=fdf)
        out = -y
        return out if out.ndim else float(out)

    def ideal(self):
        """The ideal element: ``Saturation(level, slope)`` or ``Relay(level)``."""

        if self.slope is None:
            return Relay(self.level)
        return Saturation(self.level, self.slope)
