"""Operational amplifiers of the 1960s analog computer and the linear circuits built from them.

Behavioural models of Philbrick's K2-W, K2-XA and USA-3 (Ito 1965, Section 2.1 and Table 1):
finite d.c. gain, one dominant pole, output limits and drift; the inverter/summer and the
integrator with their exact closed-loop transfer functions (the leaky integrator and its
effective pole); and :func:`computer_plant`, which replaces every ideal integrator of a
normalised plant by the hardware integrator so that the loop can be simulated exactly.

Component values and where they come from
-----------------------------------------
* d.c. gain, drift rate, output-voltage limit and rise time of the K2-W and K2-XA: Ito's
  Table 1 (``data/ito1965/table1.csv``), read by :meth:`OpAmp.from_table1`.
* USA-3: Ito's text, "a 6 db/octave fall off from a gain of 10^8 at 0.01 c/s, giving unity
  gain in the region of 1 megacycle" (quoted keys ``i65.usa3_*``).
* The dominant pole of the K2 amplifiers is *not* given numerically (Ito's Fig. 4, the K2-W
  frequency response, is lost in the OCR). It is derived from the rise time of Table 1 by
  assuming a single-pole amplifier: a unity-gain inverter (feedback factor 1/2) then has the
  closed-loop bandwidth ``omega_t / 2`` and the 10-90 % rise time ``2.2 / (omega_t / 2)``, so
  ``omega_t = 4.4 / t_r``. For the K2-W (2 us) this is a unity-gain frequency of 350 kc/s,
  the right order for a twin-triode amplifier of that period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from .._validate import positive, positive_or_inf

__all__ = [
    "OpAmp",
    "Summer",
    "Integrator",
    "computer_plant",
    "rescale_time",
]

_SECONDS_PER_DAY = 86400.0


@dataclass(frozen=True)
class OpAmp:
    """Operational amplifier with finite d.c. gain, one dominant pole and output limits.

    The open-loop gain is ``A(s) = A0 / (1 + s / omega_p)``; ``A0 = inf`` is the ideal
    amplifier, and ``pole_hz = inf`` removes the bandwidth limit.

    Parameters
    ----------
    dc_gain : float
        Open-loop d.c. gain ``A0`` (> 1, ``inf`` allowed).
    pole_hz : float
        Dominant (open-loop) pole in c/s (> 0, ``inf`` allowed).
    output_limit : float
        Output voltage limit in volts, ``|v_out| <= output_limit`` (> 0, ``inf`` allowed).
    drift_per_day : float
        Input-referred drift rate of the offset, volts per day (>= 0).
    name : str
        Label.

    References
    ----------
    Ito 1965, Section 2.1 and Table 1 (K2-W, K2-XA), and the USA-3 data in the text.

    Examples
    --------
    >>> amp = OpAmp(dc_gain=1e8, pole_hz=0.01)        # the USA-3 of Ito 2.1
    >>> round(amp.unity_gain_hz / 1e6, 6)               # "unity gain near 1 Mc/s"
    1.0
    >>> round(abs(amp.gain(2j * np.pi * 1.0)) / 1e6, 3)  # 10^6 at 1 c/s: 6 dB/octave
    1.0
    """

    dc_gain: float
    pole_hz: float = math.inf
    output_limit: float = math.inf
    drift_per_day: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if not (float(self.dc_gain) > 1.0):
            raise ValueError(f"dc_gain must lie in (1, inf], got {self.dc_gain!r}")
        positive_or_inf("pole_hz", self.pole_hz)
        positive_or_inf("output_limit", self.output_limit)
        if not (float(self.drift_per_day) >= 0.0) or math.isinf(float(self.drift_per_day)):
            raise ValueError(f"drift_per_day must lie in [0, inf), got {self.drift_per_day!r}")

    # --- constructors ----------------------------------------------------------------------
    @classmethod
    def ideal(cls) -> OpAmp:
        """The ideal amplifier: infinite gain and bandwidth, no limits, no drift."""
        return cls(dc_gain=math.inf, name="ideal")

    @classmethod
    def usa3(cls) -> OpAmp:
        """Philbrick USA-3 chopper-stabilised amplifier, from Ito's Section 2.1.

        Gain 10^8 at 0.01 c/s, falling 6 dB/octave (a dominant pole at 0.01 c/s), unity gain
        near 1 Mc/s. Output limit +-100 V and zero drift (chopper stabilised) are
        assumptions: the thesis gives neither.
        """
        from ..data import quoted

        gain = quoted("i65.usa3_gain")
        f_gain = quoted("i65.usa3_gain_freq_hz")
        limit = quoted("i65.output_limit_k2xa_volts")
        return cls(dc_gain=gain, pole_hz=f_gain, output_limit=limit, name="USA-3")

    @classmethod
    def from_table1(cls, amplifier: str, gain: str = "min") -> OpAmp:
        """K2-W or K2-XA from Ito's Table 1.

        Parameters
        ----------
        amplifier : {"K2-W", "K2-XA"}
            Which amplifier.
        gain : {"min", "max"}
            Which end of Table 1's gain range to use (the minimum is the worst case).

        Notes
        -----
        The dominant pole follows from the rise time of Table 1 (see the module notes):
        ``omega_t = 4.4 / t_r`` and ``f_p = omega_t / (2 pi A0)``.
        """
        from ..data import load_table

        if amplifier not in ("K2-W", "K2-XA"):
            raise ValueError(f"amplifier must be one of ['K2-W', 'K2-XA'], got {amplifier!r}")
        if gain not in ("min", "max"):
            raise ValueError(f"gain must be one of ['min', 'max'], got {gain!r}")
        table = load_table("ito1965", 1)
        scale = {"us": 1e-6, "mV/day": 1e-3, "V": 1.0, "1": 1.0, "Mohm": 1e6}

        def value(quantity: str, which: str, amp: str = amplifier) -> float | None:
            rows = table.where(quantity=quantity, amplifier=amp).rows()
            if not rows:
                return None
            row = rows[0]
            v = row.get(f"value_{which}")
            if v is None or v == "" or (isinstance(v, float) and math.isnan(v)):
                v = row.get("value_min")
            if v is None or v == "" or (isinstance(v, float) and math.isnan(v)):
                return None
            return abs(float(v)) * scale[str(row.get("unit"))]

        a0 = value("open_loop_gain_dc", gain)
        if a0 is None:
            # Table 1 prints one gain range (under the K2-W); the K2-XA has "increased gain",
            # so the K2-W range is a lower bound for it.
            a0 = value("open_loop_gain_dc", gain, "K2-W")
        t_rise = value("rise_time_unity_gain_inverter", "min")
        drift = value("drift_rate_referred_to_input", "max")
        limit = value("output_voltage_at_max_current", "max")
        omega_t = 4.4 / t_rise
        pole_hz = omega_t / (2.0 * math.pi * a0)
        return cls(
            dc_gain=a0,
            pole_hz=pole_hz,
            output_limit=limit,
            drift_per_day=drift,
            name=amplifier,
        )

    # --- properties ------------------------------------------------------------------------
    @property
    def is_ideal(self) -> bool:
        """True for infinite d.c. gain."""
        return math.isinf(self.dc_gain)

    @property
    def unity_gain_hz(self) -> float:
        """Frequency (c/s) at which ``|A(j omega)| = 1``: ``f_p sqrt(A0^2 - 1)``."""
        if self.is_ideal or math.isinf(self.pole_hz):
            return math.inf
        return self.pole_hz * math.sqrt(self.dc_gain**2 - 1.0)

    def gain(self, s: complex | np.ndarray) -> complex | np.ndarray:
        """Open-loop gain ``A(s)`` at complex frequency ``s`` (rad/s)."""
        s = np.asarray(s, dtype=complex)
        if self.is_ideal:
            out = np.full_like(s, np.inf)
        elif math.isinf(self.pole_hz):
            out = np.full_like(s, self.dc_gain)
        else:
            out = self.dc_gain / (1.0 + s / (2.0 * math.pi * self.pole_hz))
        return out if out.ndim else complex(out)

    def offset_after(self, hours: float) -> float:
        """Input-referred offset (V) accumulated ``hours`` after balancing, at the drift rate."""
        hours = float(hours)
        if not (hours >= 0.0) or math.isinf(hours):
            raise ValueError(f"hours must lie in [0, inf), got {hours!r}")
        return self.drift_per_day * hours / 24.0

    def clip(self, v: float | np.ndarray) -> float | np.ndarray:
        """Apply the output-voltage limit."""
        return np.clip(v, -self.output_limit, self.output_limit)


def _poly(x: float | list[float]) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


@dataclass(frozen=True)
class Summer:
    """Inverting summer (an inverter for one unit input) built from an :class:`OpAmp`.

    Input ``k`` has the nominal gain ``-gains[k]`` (``R_f / R_k``). With the open-loop gain
    ``A(s)`` the exact closed-loop transfer of input ``k`` is

    ``H_k(s) = -g_k A(s) / (A(s) + N)``,  ``N = 1 + sum(g)`` (the noise gain),

    so the static gain error is ``N / (A0 + N)`` and the closed-loop pole lies at
    ``-omega_p (A0 + N) / N``.

    Parameters
    ----------
    amp : OpAmp
        The amplifier.
    gains : tuple of float
        Nominal input gains ``R_f / R_k`` (each > 0).

    References
    ----------
    Ito 1965, Section 2.1; Fig. 51 (amps 1-3 are summers and inverters).

    Examples
    --------
    >>> inv = Summer(OpAmp(dc_gain=15000.0))
    >>> round(inv.gain_error(), 8)              # 2 / 15002
    0.00013332
    >>> Summer(OpAmp.ideal()).gain_error()
    0.0
    """

    amp: OpAmp
    gains: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        if len(self.gains) == 0:
            raise ValueError("gains must hold at least one input gain")
        for g in self.gains:
            positive("gains", g)

    @property
    def noise_gain(self) -> float:
        """``N = 1 + sum(gains)``."""
        return 1.0 + float(sum(self.gains))

    def gain_error(self, input: int = 0) -> float:
        """Relative static gain error ``1 - |H_k(0)| / g_k = N / (A0 + N)``."""
        self._check_input(input)
        if self.amp.is_ideal:
            return 0.0
        return self.noise_gain / (self.amp.dc_gain + self.noise_gain)

    def bandwidth_hz(self) -> float:
        """Closed-loop -3 dB frequency (c/s), ``f_p (A0 + N) / N``."""
        if self.amp.is_ideal or math.isinf(self.amp.pole_hz):
            return math.inf
        return self.amp.pole_hz * (self.amp.dc_gain + self.noise_gain) / self.noise_gain

    def tf(self, input: int = 0) -> control.TransferFunction:
        """Exact closed-loop transfer function of input ``input`` (s in rad/s), sign included."""
        self._check_input(input)
        g = float(self.gains[input])
        N = self.noise_gain
        if self.amp.is_ideal:
            return control.tf([-g], [1.0])
        A0 = self.amp.dc_gain
        k = -g * A0 / (A0 + N)
        if math.isinf(self.amp.pole_hz):
            return control.tf([k], [1.0])
        wc = 2.0 * math.pi * self.bandwidth_hz()
        return control.tf([k], [1.0 / wc, 1.0])

    def _check_input(self, input: int) -> None:
        if not (0 <= int(input) < len(self.gains)):
            raise ValueError(f"input must lie in [0, {len(self.gains) - 1}], got {input!r}")


@dataclass(frozen=True)
class Integrator:
    """Inverting integrator (input resistors, feedback capacitor) built from an :class:`OpAmp`.

    Nominally ``v_out = -sum_k (g_k / RC) int v_k dt``. With the open-loop gain ``A(s)`` the
    exact transfer of input ``k`` is

    ``H_k(s) = -(g_k / RC) A(s) / (s (1 + A(s)) + G / RC)``,  ``G = sum(g)``.

    For a constant gain ``A0`` this is the *leaky integrator*
    ``-(g_k A0 / G) / (1 + s RC (1 + A0) / G)`` with its pole at
    ``p = -G / (RC (1 + A0))`` (:meth:`leak_pole`). With the dominant pole it is of second
    order, ``-(g_k/RC) A0 / (s^2/omega_p + s (1 + A0 + G/(RC omega_p)) + G/RC)``, whose second
    pole lies near ``-omega_t``.

    Parameters
    ----------
    amp : OpAmp
        The amplifier (Ito used the USA-3 for integrators).
    rc : float
        Time constant ``RC`` of the unit input, seconds (> 0).
    gains : tuple of float
        Input gains relative to the unit input (each > 0).

    References
    ----------
    Ito 1965, Section 2.1 (USA-3 "for use as integrators") and Fig. 51.

    Examples
    --------
    >>> integ = Integrator(OpAmp(dc_gain=15000.0), rc=1.0)
    >>> round(integ.leak_pole() * 15001.0, 9)   # -1 / (RC (1 + A0))
    -1.0
    >>> Integrator(OpAmp.ideal()).leak_pole()
    0.0
    """

    amp: OpAmp
    rc: float = 1.0
    gains: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        positive("rc", self.rc)
        if len(self.gains) == 0:
            raise ValueError("gains must hold at least one input gain")
        for g in self.gains:
            positive("gains", g)

    @property
    def total_gain(self) -> float:
        """``G = sum(gains)``."""
        return float(sum(self.gains))

    def leak_pole(self) -> float:
        """The integrator's slow pole (rad/s): exact root of the closed-loop denominator.

        For an amplifier without a dominant pole it is ``-G / (RC (1 + A0))``; with one, the
        smaller root of ``s^2/omega_p + s (1 + A0 + G/(RC omega_p)) + G/RC``.
        """
        if self.amp.is_ideal:
            return 0.0
        return float(max(self.poles().real))

    def poles(self) -> np.ndarray:
        """All poles (rad/s) of the closed-loop transfer, computed from the closed form."""
        if self.amp.is_ideal:
            return np.array([0.0])
        A0, G, RC = self.amp.dc_gain, self.total_gain, self.rc
        if math.isinf(self.amp.pole_hz):
            return np.array([-G / (RC * (1.0 + A0))])
        wp = 2.0 * math.pi * self.amp.pole_hz
        a, b, c = 1.0 / wp, 1.0 + A0 + G / (RC * wp), G / RC
        disc = b * b - 4.0 * a * c
        if disc >= 0:
            q = -0.5 * (b + math.sqrt(disc))  # numerically stable pair of real roots
            return np.array(sorted([q / a, c / q]))
        root = complex(-b, math.sqrt(-disc)) / (2.0 * a)
        return np.array([root, root.conjugate()])

    def tf(self, input: int = 0) -> control.TransferFunction:
        """Exact closed-loop transfer of input ``input`` (s in rad/s), sign included."""
        if not (0 <= int(input) < len(self.gains)):
            raise ValueError(f"input must lie in [0, {len(self.gains) - 1}], got {input!r}")
        g, G, RC = float(self.gains[input]), self.total_gain, self.rc
        if self.amp.is_ideal:
            return control.tf([-g / RC], [1.0, 0.0])
        A0 = self.amp.dc_gain
        if math.isinf(self.amp.pole_hz):
            return control.tf([-g * A0 / RC], [1.0 + A0, G / RC])
        wp = 2.0 * math.pi * self.amp.pole_hz
        return control.tf([-g * A0 / RC], [1.0 / wp, 1.0 + A0 + G / (RC * wp), G / RC])

    def drift_rate(self, offset: float) -> float:
        """Output ramp rate (V/s) caused by an input-referred offset ``offset`` (V).

        The summing junction sits at ``offset`` instead of 0, so the capacitor charges with
        ``G offset / R``: ``dv/dt = G offset / RC`` (sign of the offset).
        """
        return self.total_gain * float(offset) / self.rc

    def time_to_limit(self, offset: float) -> float:
        """Seconds until an offset-driven ramp from 0 V reaches the output limit."""
        rate = abs(self.drift_rate(offset))
        if rate == 0.0 or math.isinf(self.amp.output_limit):
            return math.inf
        return self.amp.output_limit / rate


def rescale_time(sys: control.TransferFunction, time_scale: float) -> control.TransferFunction:
    """Express a transfer function of computer time in problem time.

    With computer time ``t_c = time_scale * t_p`` a transfer ``H_c(s_c)`` becomes
    ``H_p(s_p) = H_c(s_p / time_scale)``.

    Parameters
    ----------
    sys : control.TransferFunction
        SISO transfer function of ``s_c``.
    time_scale : float
        Computer seconds per problem time unit (> 0).

    Returns
    -------
    control.TransferFunction

    References
    ----------
    Hopkins 1964, Section II.B (real-time recordings, 0.5-s timing marks); Ito 1965, 3.6.

    Examples
    --------
    >>> H = rescale_time(control.tf([1.0], [0.01, 0.0]), 0.01)   # RC = 10 ms integrator
    >>> H.num[0][0].tolist(), H.den[0][0].tolist()
    ([1.0], [1.0, 0.0])
    """
    beta = positive("time_scale", time_scale)
    num = _poly(sys.num[0][0])
    den = _poly(sys.den[0][0])
    # H(s/beta): coefficient of s^k is divided by beta^k; then normalise.
    num_s = num * beta ** -np.arange(len(num) - 1, -1, -1.0)
    den_s = den * beta ** -np.arange(len(den) - 1, -1, -1.0)
    lead = den_s[0]
    return control.tf(num_s / lead, den_s / lead)


def computer_plant(
    plant: control.TransferFunction,
    amp: OpAmp,
    time_scale: float = 1.0,
    *,
    summer: OpAmp | None = None,
    bandwidth: bool = True,
) -> control.TransferFunction:
    """The plant as the analog computer realises it, in problem time.

    Every ideal integrator ``1/s`` of the plant (written as a polynomial in ``1/s``) is
    replaced by the sign-restored hardware integrator ``-H(s)`` of :class:`Integrator` with
    ``RC = time_scale``, and, if ``summer`` is given, the result is multiplied by the closed-loop
    transfer of a unit inverter built from ``summer`` (the error summer of the loop). The
    substitution is exact for a realisation with one amplifier per integrator whose
    coefficients are set by ideal potentiometers.

    Parameters
    ----------
    plant : control.TransferFunction
        Strictly proper SISO plant of problem time.
    amp : OpAmp
        Amplifier used for the integrators.
    time_scale : float
        Computer seconds per problem time unit (> 0): the integrators' RC.
    summer : OpAmp, optional
        Amplifier of the error summer/inverter in the loop.
    bandwidth : bool
        Keep the amplifiers' dominant poles (True) or only their finite d.c. gain (False).

    Returns
    -------
    control.TransferFunction
        The realised plant; equal to ``plant`` for ideal amplifiers.

    References
    ----------
    Ito 1965, Section 2.1 and Fig. 51; Hopkins 1964, Fig. 7.

    Examples
    --------
    >>> G = control.tf([1.0], [1.0, 1.6, 0.0])             # Hopkins' plant, zeta = 0.8
    >>> Gh = computer_plant(G, OpAmp(dc_gain=15000.0))
    >>> p = sorted(float(v) for v in np.real(control.poles(Gh)))
    >>> round(p[0], 4), round(p[1] * 15001, 4)              # the free pole leaks to -1/(1 + A0)
    (-1.6, -1.0)
    """
    if not isinstance(plant, control.TransferFunction):
        raise ValueError("plant must be a control.TransferFunction")
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise ValueError("plant must be SISO")
    beta = positive("time_scale", time_scale)
    num = np.trim_zeros(_poly(plant.num[0][0]), "f")
    den = np.trim_zeros(_poly(plant.den[0][0]), "f")
    n = len(den) - 1
    if len(num) - 1 >= n:
        raise ValueError("plant must be strictly proper")
    num = np.concatenate([np.zeros(n + 1 - len(num)), num])  # pad to degree n
    use = amp if bandwidth else OpAmp(dc_gain=amp.dc_gain, name=amp.name)
    integ = rescale_time(-Integrator(use, rc=beta).tf(), beta)
    P = _poly(integ.num[0][0])
    Q = _poly(integ.den[0][0])
    # G = sum_i b_i s^i / sum_i a_i s^i = sum_i b_i z^(n-i) / sum_i a_i z^(n-i),  z = P/Q.
    new_num = np.zeros(1)
    new_den = np.zeros(1)
    for i in range(n + 1):
        coef_b = num[n - i]
        coef_a = den[n - i]
        term = np.array([1.0])
        for _ in range(n - i):
            term = np.polymul(term, P)
        for _ in range(i):
            term = np.polymul(term, Q)
        new_num = np.polyadd(new_num, coef_b * term)
        new_den = np.polyadd(new_den, coef_a * term)
    new_num = np.trim_zeros(new_num, "f")
    new_den = np.trim_zeros(new_den, "f")
    lead = new_den[0]
    out = control.tf(new_num / lead, new_den / lead)
    if summer is not None:
        inv = rescale_time(-Summer(summer if bandwidth else OpAmp(summer.dc_gain)).tf(), beta)
        out = control.tf(
            np.polymul(_poly(out.num[0][0]), _poly(inv.num[0][0])),
            np.polymul(_poly(out.den[0][0]), _poly(inv.den[0][0])),
        )
    return out
