"""Dynamic circuit models of Ito's on-off, dead-zone, backlash and variable-gain elements.

* :class:`RegenerativeComparator`: on-off with hysteresis by positive feedback around an
  amplifier (Ito Fig. 10, and with fast parameters the Schmitt trigger of Fig. 11). Finite
  loop gain, the amplifier's dominant pole and its slew rate (finite output current into the
  load capacitance) make the switching take time; the input keeps moving meanwhile, so the
  hysteresis width *seen on the oscilloscope* grows with the input slope, i.e. with the
  amplitude (the ~10 % drift of Ito 2.3.2).
* :class:`OnOffDeadZone`: on-off with dead zone as the sum of two on-off elements (Fig. 15).
* :class:`DeadZoneBacklash` (Fig. 16) and :class:`DiodeBacklash` (Fig. 17), with
  :func:`ideal_backlash` (the play operator) to compare against.
* :class:`VariableGainAmplifier`: the two circuits of Fig. 20 and their calibration curves
  (Fig. 21).

The non-piecewise-linear dynamics are integrated with ``scipy.integrate.solve_ivp`` (Radau,
tight tolerances); that is the only route for smooth nonlinearities.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .._elements import Relay
from .._validate import nonnegative, positive, positive_or_inf
from ._amp import OpAmp
from ._diode import DeadZoneLimiter, Diode, FeedbackLimiter
from ._drive import integrate
from ._radau import SmallRadau

__all__ = [
    "RegenerativeComparator",
    "OnOffDeadZone",
    "DeadZoneBacklash",
    "DiodeBacklash",
    "ideal_backlash",
    "VariableGainAmplifier",
]


def _check_delta(delta: float, clamp: float | None) -> None:
    """Validate a factory's ``delta`` (and ``clamp``) before the clamp is derived from it."""
    if clamp is None:
        positive("delta", delta)
        return
    L = positive("clamp", clamp)
    d = float(delta)
    if not (0.0 < d < L):
        raise ValueError(f"delta must lie in (0, clamp) = (0, {L:g}), got {delta!r}")


@dataclass(frozen=True)
class RegenerativeComparator:
    """On-off with hysteresis by positive feedback (Ito Figs. 10 and 11), with its dynamics.

    An amplifier of d.c. gain ``A0`` and unity-gain frequency ``omega_t`` (dominant time
    constant ``tau = A0 / omega_t``), slew rate ``SR`` and an output clamp at ``+-L`` (the
    zener/diode feedback of the stage, stiffness ``c omega_t``) receives ``u = x + beta y``
    with ``beta = delta / L``:

    ``dy/dt = SR tanh(r / SR)``,  ``r = omega_t u - y / tau - c omega_t DZ_L(y)``,

    where ``DZ_L`` is the unit dead zone of half-width ``L``. A saturation element after the
    stage (Ito: "a saturation element had to follow it to reshape the waveform") gives the
    output ``h clip(y / (rho L), -1, 1)``. As ``A0, omega_t, SR -> inf`` it becomes
    ``Relay(h, hysteresis=delta)``; the quasi-static threshold is :meth:`static_half_width`
    (closed form). Switching takes about ``L / SR``, during which a sinusoid moves on by
    ``x' L / SR``: the loop drawn on the oscilloscope widens with the input slope, i.e. with the
    amplitude (Ito's 10 % drift).

    Parameters
    ----------
    h : float
        Output level after reshaping (> 0).
    delta : float
        Design half-width of the hysteresis (``beta L``), volts (> 0, < L).
    clamp : float
        Output clamp ``L`` of the stage, volts (> 0).
    dc_gain : float
        ``A0`` (> 1/beta for bistability; ``inf`` allowed).
    unity_gain : float
        ``omega_t`` in rad/s (> 0, ``inf`` allowed).
    slew_rate : float
        Volts per second (> 0, ``inf`` allowed): output current over load capacitance.
    reshape : float
        ``rho`` in (0, 1]: fraction of ``L`` at which the reshaping limiter saturates.
    clamp_stiffness : float
        ``c`` (> 1): clamp conductance relative to the amplifier's.

    References
    ----------
    Ito 1965, Section 2.3.2, Figs. 10-13 (the 10 % drift; the Schmitt trigger).

    Examples
    --------
    >>> c = RegenerativeComparator(h=10.0, delta=5.0, clamp=10.0, dc_gain=15000.0,
    ...                            unity_gain=2.2e6, slew_rate=1e6)
    >>> round(c.static_half_width(), 4)            # beta L - L / A0
    4.9993
    """

    h: float
    delta: float
    clamp: float
    dc_gain: float
    unity_gain: float = math.inf
    slew_rate: float = math.inf
    reshape: float = 0.2
    clamp_stiffness: float = 1e3

    def __post_init__(self) -> None:
        positive("h", self.h)
        positive("clamp", self.clamp)
        d = float(self.delta)
        if not (0.0 < d < self.clamp):
            raise ValueError(f"delta must lie in (0, clamp) = (0, {self.clamp}), got {d!r}")
        if not (float(self.dc_gain) * self.beta > 1.0):
            raise ValueError(
                f"dc_gain must exceed 1/beta = {1.0 / self.beta:.6g} (bistability), "
                f"got {self.dc_gain!r}"
            )
        positive_or_inf("unity_gain", self.unity_gain)
        positive_or_inf("slew_rate", self.slew_rate)
        if not (0.0 < float(self.reshape) <= 1.0):
            raise ValueError(f"reshape must lie in (0, 1], got {self.reshape!r}")
        if not (float(self.clamp_stiffness) > 1.0):
            raise ValueError(f"clamp_stiffness must lie in (1, inf), got {self.clamp_stiffness!r}")

    @classmethod
    def positive_feedback(
        cls,
        h: float,
        delta: float,
        amp: OpAmp,
        *,
        clamp: float | None = None,
        load_capacitance: float = 1e-9,
        output_current: float = 1e-3,
        reshape: float = 0.2,
    ) -> RegenerativeComparator:
        """Ito's Fig. 10 built on a K2-type amplifier.

        ``omega_t`` from the amplifier's dominant pole and d.c. gain, and
        ``SR = output_current / load_capacitance``. Defaults: 1 mA (the K2-W's maximum output
        current, Table 1) into 1 nF (assumption: plug-in wiring, the reshaping limiter's input
        and the oscilloscope lead); clamp ``2 delta`` (assumption) unless given.
        """
        if amp.is_ideal:
            raise ValueError("amp must have a finite dc_gain")
        _check_delta(delta, clamp)
        positive("load_capacitance", load_capacitance)
        positive("output_current", output_current)
        L = 2.0 * float(delta) if clamp is None else float(clamp)
        wt = 2.0 * math.pi * amp.unity_gain_hz
        return cls(
            h=h,
            delta=delta,
            clamp=L,
            dc_gain=amp.dc_gain,
            unity_gain=wt,
            slew_rate=output_current / load_capacitance,
            reshape=reshape,
        )

    @classmethod
    def schmitt(cls, h: float, delta: float) -> RegenerativeComparator:
        """Ito's Fig. 11 Schmitt trigger (behavioural; assumed values).

        A cathode-coupled pair has a modest loop gain but a fast regeneration: ``A0 = 50``,
        unity-gain frequency 20 Mc/s and ``SR = 10^8 V/s`` (10 V in 0.1 us), all assumptions
        typical of the twin-triode triggers of the period; no reshaping needed (``rho = 0.05``),
        clamp ``2 delta``.
        """
        _check_delta(delta, None)
        return cls(
            h=h,
            delta=delta,
            clamp=2.0 * delta,
            dc_gain=50.0,
            unity_gain=2.0 * math.pi * 20e6,
            slew_rate=1e8,
            reshape=0.05,
        )

    @property
    def beta(self) -> float:
        """Positive-feedback fraction ``delta / L``."""
        return float(self.delta) / float(self.clamp)

    def static_half_width(self) -> float:
        """Switching threshold for a quasi-static input (closed form): ``beta L - L / A0``.

        In the low state ``y = -L`` the net drive is ``omega_t (x - beta L) + L / tau``; it
        turns positive, and regeneration starts, at ``x = beta L - L / (omega_t tau)``.
        """
        return self.beta * self.clamp - self.clamp / self.dc_gain

    def ideal(self):
        """``nlservo.Relay(h, hysteresis=delta)``."""

        return Relay(self.h, hysteresis=self.delta)

    def rhs(self, y: float, x: float) -> float:
        """``dy/dt`` of the stage for input ``x``."""
        if math.isinf(self.unity_gain):
            raise ValueError("rhs needs a finite unity_gain")
        L, wt = self.clamp, self.unity_gain
        excess = y - L if y > L else (y + L if y < -L else 0.0)
        r = wt * (x + self.beta * y) - y * wt / self.dc_gain - self.clamp_stiffness * wt * excess
        if math.isinf(self.slew_rate):
            return r
        return self.slew_rate * math.tanh(r / self.slew_rate)

    def _rhs_function(self) -> Callable[[float, float], float]:
        """:meth:`rhs` as a closure over its constants: the same operations in the same order,
        hence the same value bit for bit, without the per-call attribute look-ups."""
        if math.isinf(self.unity_gain):
            raise ValueError("rhs needs a finite unity_gain")
        L, wt, beta, a0 = self.clamp, self.unity_gain, self.beta, self.dc_gain
        c, sr = self.clamp_stiffness, self.slew_rate
        tanh = math.tanh

        if math.isinf(sr):

            def rhs(y: float, x: float) -> float:
                excess = y - L if y > L else (y + L if y < -L else 0.0)
                return wt * (x + beta * y) - y * wt / a0 - c * wt * excess

        else:

            def rhs(y: float, x: float) -> float:
                excess = y - L if y > L else (y + L if y < -L else 0.0)
                return sr * tanh((wt * (x + beta * y) - y * wt / a0 - c * wt * excess) / sr)

        return rhs

    def output(self, y: float | np.ndarray) -> float | np.ndarray:
        """Reshaped output ``h clip(y / (rho L), -1, 1)``."""
        return self.h * np.clip(np.asarray(y) / (self.reshape * self.clamp), -1.0, 1.0)

    def respond(
        self,
        x: Callable[[float], float],
        t_end: float,
        y0: float | None = None,
        max_step: float = np.inf,
    ):
        """Integrate the stage for the input ``x(t)`` (Radau, rtol 1e-9).

        Returns the ``solve_ivp`` result (run by ``_drive.integrate``, solve_ivp's loop without
        its per-step numpy work); ``t_events[0]`` holds the times where ``y`` crosses 0.
        """
        positive("t_end", t_end)
        y0 = -self.clamp if y0 is None else float(y0)
        rhs = self._rhs_function()

        def f(t, z):
            return [rhs(z[0], x(t))]

        def crossing(t, z):
            return z[0]

        with np.errstate(divide="ignore"):  # Radau's step control on an exactly flat clamp
            return integrate(  # solve_ivp's loop, lean
                f,
                (0.0, t_end),
                [y0],
                SmallRadau,  # scipy's Radau algorithm in floats
                rtol=1e-9,
                atol=1e-9 * self.clamp,
                events=crossing,
                dense_output=True,
                list_fun=f,
                max_step=max_step,
            )

    def apparent_half_width(self, amplitude: float, frequency: float, cycles: int = 2) -> float:
        """Half-width of the hysteresis loop drawn by a sinusoid ``a sin(2 pi f t)``.

        The switching points are taken where the stage output crosses zero (the vertical edges
        of the oscilloscope loop), in the last full cycle: ``(x_up - x_down) / 2``.

        Raises
        ------
        ValueError
            If the element does not switch at this amplitude.
        """
        a = positive("amplitude", amplitude)
        f = positive("frequency", frequency)
        w = 2.0 * math.pi * f
        period = 1.0 / f
        sol = self.respond(lambda t: a * math.sin(w * t), cycles * period, max_step=period / 50)
        te = sol.t_events[0]
        ye = sol.sol(te + 1e-12 * period)[0] if te.size else np.zeros(0)
        if te.size < 2:
            raise ValueError(
                f"the element does not switch at amplitude={a!r} (static threshold "
                f"{self.static_half_width():.6g})"
            )
        up = [t for t, yy in zip(te, ye, strict=True) if yy > 0]
        dn = [t for t, yy in zip(te, ye, strict=True) if yy < 0]
        if not up or not dn:
            raise ValueError(f"the element does not switch both ways at amplitude={a!r}")
        x_up = a * math.sin(w * up[-1])
        x_dn = a * math.sin(w * dn[-1])
        return 0.5 * (x_up - x_dn)

    def drift(self, frequency: float, low: float = 1.0, high: float = 5.0) -> float:
        """Relative change of the apparent width when the peak input goes from ``low`` to
        ``high`` times the hysteresis width ``2 delta`` (Ito 2.3.2 quotes 1 -> 5)."""
        w_lo = self.apparent_half_width(low * 2.0 * self.delta, frequency)
        w_hi = self.apparent_half_width(high * 2.0 * self.delta, frequency)
        return (w_hi - w_lo) / w_lo

    def switching_delay(self, slope: float) -> float:
        """Time from the quasi-static threshold to the stage output's zero crossing for a ramp.

        The input rises at ``slope`` volts per second through :meth:`static_half_width`, starting
        from the low state. During this delay the input moves on by ``slope * delay``: the
        switching point seen in a loop lags the set threshold by that much (the drift mechanism
        of Ito 2.3.2, applied to any slope). For a slew-limited stage the delay tends to about
        ``L / SR`` as the slope grows; it is never below the regeneration time.

        Parameters
        ----------
        slope : float
            Input slope through the threshold, volts per second (> 0).

        Returns
        -------
        float
            Delay in seconds.

        Raises
        ------
        ValueError
            If ``slope`` is not positive or the stage has an infinite ``unity_gain``.

        References
        ----------
        Ito 1965, Section 2.3.2 (Fig. 10).

        Examples
        --------
        >>> c = RegenerativeComparator(h=10.0, delta=5.0, clamp=10.0, dc_gain=15000.0,
        ...                            unity_gain=2.2e6, slew_rate=1e6)
        >>> d = c.switching_delay(1e4)                 # 10 V/ms
        >>> 10.0 / 1e6 < d < 3e-5                      # about L / SR = 10 us, plus regeneration
        True
        """
        s = positive("slope", slope)
        if math.isinf(self.unity_gain):
            raise ValueError("switching_delay needs a finite unity_gain")
        th = self.static_half_width()
        regen = 1.0 / (self.unity_gain * self.beta)
        slew = 0.0 if math.isinf(self.slew_rate) else self.clamp / self.slew_rate
        # start a little below the threshold (the low state is an equilibrium there)
        lead = max(1e-3 * self.delta / s, 10.0 * regen)
        x0 = th - s * lead
        horizon = lead + 200.0 * (regen + slew) + 10.0 * self.clamp / (s + self.unity_gain)

        def crossing(t, z):
            return z[0]

        crossing.terminal = True
        crossing.direction = 1
        rhs = self._rhs_function()

        def f(t, z):
            return [rhs(z[0], x0 + s * t)]

        with np.errstate(divide="ignore"):  # Radau's step control on an exactly flat clamp
            sol = integrate(  # solve_ivp's loop, lean
                f,
                (0.0, horizon),
                [-self.clamp],
                SmallRadau,  # scipy's Radau algorithm in floats
                rtol=1e-9,
                atol=1e-9 * self.clamp,
                events=crossing,
                max_step=lead / 20.0,
                list_fun=f,
            )
        te = sol.t_events[0]
        if te.size == 0:
            raise ValueError(f"the element does not switch within {horizon:.3g} s at slope={s!r}")
        return float(te[0] - lead)


@dataclass(frozen=True)
class OnOffDeadZone:
    """On-off with dead zone as the sum of two on-off elements (Ito Fig. 15).

    ``y = (h/2) [N_a(x - delta) + N_b(x + delta)] / (h/2)``: each on-off element is a
    :class:`FeedbackLimiter` with ``slope=None`` and output ``+-h/2`` (the second with relative
    level error ``mismatch``). Inside the dead zone the two outputs cancel only if the levels
    match; outside they add to ``+-h``.

    Parameters
    ----------
    h : float
        Output level (> 0).
    delta : float
        Dead-zone half-width, volts (> 0).
    amp : OpAmp
        Amplifier of each on-off element.
    mismatch : float
        Relative level error of the second element, ``|mismatch| < 1``.
    diode : Diode
        Zener/diode law of the clamps.
    bias_resistance : float
        Series resistance of each clamp, ohms (>= 0).

    References
    ----------
    Ito 1965, Section 2.3.3, Figs. 14 and 15.

    Examples
    --------
    >>> dz = OnOffDeadZone(h=10.0, delta=2.0, amp=OpAmp(dc_gain=15000.0))
    >>> [round(float(v), 1) + 0.0 for v in dz([-3.0, 0.0, 3.0])]   # zener knees: 1 % high
    [-10.1, 0.0, 10.1]
    """

    h: float
    delta: float
    amp: OpAmp = field(default_factory=lambda: OpAmp(dc_gain=15000.0))
    mismatch: float = 0.0
    diode: Diode = field(default_factory=Diode)
    bias_resistance: float = 250.0

    def __post_init__(self) -> None:
        positive("h", self.h)
        positive("delta", self.delta)
        nonnegative("bias_resistance", self.bias_resistance)
        if not (abs(float(self.mismatch)) < 1.0):
            raise ValueError(f"mismatch must lie in (-1, 1), got {self.mismatch!r}")

    def _elements(self) -> tuple[FeedbackLimiter, FeedbackLimiter]:
        half = 0.5 * self.h
        rb = self.bias_resistance
        a = FeedbackLimiter(half, slope=None, amp=self.amp, diode=self.diode, bias_resistance=rb)
        b = FeedbackLimiter(
            half * (1.0 + self.mismatch),
            slope=None,
            amp=self.amp,
            diode=self.diode,
            bias_resistance=rb,
        )
        return a, b

    def __call__(self, x: float | np.ndarray) -> float | np.ndarray:
        """Output for input ``x``."""
        x = np.asarray(x, dtype=float)
        a, b = self._elements()
        y = np.asarray(a(x - self.delta)) + np.asarray(b(x + self.delta))
        return y if y.ndim else float(y)

    def ideal(self):
        """``nlservo.Relay(h, deadzone=delta)``."""

        return Relay(self.h, deadzone=self.delta)


def ideal_backlash(x: np.ndarray, width: float, y0: float = 0.0) -> np.ndarray:
    """The ideal backlash (play operator) of half-width ``width`` applied to samples ``x``.

    ``y_k = clip(y_{k-1}, x_k - width, x_k + width)``.

    Parameters
    ----------
    x : array_like
        Input samples in time order.
    width : float
        Half-width of the backlash (>= 0).
    y0 : float
        Output before the first sample.

    Returns
    -------
    ndarray

    References
    ----------
    Ito 1965, Section 2.3.4.

    Examples
    --------
    >>> ideal_backlash([0.0, 2.0, 1.5, 0.0], 1.0).tolist()
    [0.0, 1.0, 1.0, 1.0]
    """
    width = nonnegative("width", width)
    x = np.asarray(x, dtype=float)
    y = np.empty_like(x)
    prev = float(y0)
    for k, xk in enumerate(x):
        prev = min(max(prev, xk - width), xk + width)
        y[k] = prev
    return y


@dataclass(frozen=True)
class DeadZoneBacklash:
    """Backlash from a dead zone in a high-gain loop (Ito Fig. 16).

    ``dy/dt = (K / T) DZ(x - y)``: the output follows the input with the time constant
    ``T / K`` whenever ``|x - y|`` exceeds the dead zone ``width``, and holds otherwise. It
    becomes the ideal backlash as ``K/T -> inf``; the thesis advises input frequencies below
    ``K / 100T``. In the tracking phase the lag error is ``x' T / K`` (<= ``a omega T / K`` for
    a sinusoid), which is the origin of that rule.

    Parameters
    ----------
    width : float
        Half-width of the backlash (dead zone), volts (> 0).
    gain : float
        Loop gain ``K`` (> 0).
    time_constant : float
        Integrator time constant ``T``, seconds (> 0).
    deadzone : DeadZoneLimiter, optional
        Hardware dead zone (soft corners); default ideal.

    References
    ----------
    Ito 1965, Section 2.3.4, Fig. 16.

    Examples
    --------
    >>> bl = DeadZoneBacklash(width=1.0, gain=100.0, time_constant=1.0)
    >>> bl.frequency_limit()                       # K / 100T, rad/s
    1.0
    """

    width: float
    gain: float
    time_constant: float
    deadzone: DeadZoneLimiter | None = None

    def __post_init__(self) -> None:
        positive("width", self.width)
        positive("gain", self.gain)
        positive("time_constant", self.time_constant)

    def frequency_limit(self, factor: float = 0.01) -> float:
        """``factor K / T`` (the thesis: ``factor = 1/100``)."""
        return positive("factor", factor) * self.gain / self.time_constant

    def _dz(self, v: float) -> float:
        if self.deadzone is not None:
            return float(self.deadzone(v))
        w = self.width
        return v - w if v > w else (v + w if v < -w else 0.0)

    def respond(self, x: Callable[[float], float], t: np.ndarray, y0: float = 0.0) -> np.ndarray:
        """Output at the times ``t`` for the input ``x(t)`` (LSODA, rtol 1e-10)."""
        t = np.asarray(t, dtype=float)
        k = self.gain / self.time_constant
        sol = solve_ivp(
            lambda tt, z: [k * self._dz(x(tt) - z[0])],
            (t[0], t[-1]),
            [y0],
            t_eval=t,
            method="LSODA",
            rtol=1e-10,
            atol=1e-12,
            max_step=(t[-1] - t[0]) / 2000,
        )
        return sol.y[0]

    def sine_response(self, amplitude: float, omega: float, t: np.ndarray) -> np.ndarray:
        """Output at the times ``t`` for ``x = a sin(omega t)`` from rest (``y(0) = 0``), exact.

        With the ideal dead zone the circuit is piecewise linear: it holds (``y`` constant)
        while ``|x - y| <= width`` and otherwise follows ``dy/dt = (K/T)(x -+ width - y)``,
        whose solution is the sinusoidal steady state plus a decaying exponential. A hold
        ends where ``a sin(omega t)`` reaches ``y +- width`` (``arcsin``, closed form); a
        tracking phase ends where the lag ``x -+ width - y`` returns to zero, which happens
        once, while ``x`` moves back, between the input's next extremum and the one after
        (``brentq`` on that bracket, to machine precision). :meth:`respond` integrates the
        same circuit numerically for any input (and the hardware dead zone).

        Parameters
        ----------
        amplitude, omega : float
            ``a`` (> 0) and ``omega`` in rad/s (> 0).
        t : array_like
            Increasing times (>= 0).

        Returns
        -------
        ndarray
            ``y`` at ``t``.

        Raises
        ------
        ValueError
            If the element has a hardware ``deadzone`` (no closed form), or for bad input.

        References
        ----------
        Ito 1965, Section 2.3.4, Fig. 16.

        Examples
        --------
        >>> bl = DeadZoneBacklash(width=1.0, gain=100.0, time_constant=1.0)
        >>> t = np.linspace(0.0, 2 * math.pi, 2001)
        >>> y = bl.sine_response(5.0, 1.0, t)
        >>> ref = bl.respond(lambda tt: 5.0 * math.sin(tt), t)    # LSODA, rtol 1e-10
        >>> bool(np.max(np.abs(y - ref)) < 1e-8)
        True
        """
        if self.deadzone is not None:
            raise ValueError("sine_response needs the ideal dead zone (deadzone=None)")
        a = positive("amplitude", amplitude)
        om = positive("omega", omega)
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or np.any(t < 0) or np.any(np.diff(t) < 0):
            raise ValueError("t must be a 1-D array of increasing times >= 0")
        k, w = self.gain / self.time_constant, self.width
        kk = k * k + om * om
        two_pi = 2.0 * math.pi

        def y_p(tt, sgn):  # steady state of dy/dt = k (x - sgn w - y)
            return a * k * (k * math.sin(om * tt) - om * math.cos(om * tt)) / kk - sgn * w

        def next_theta(base: float, after: float) -> float:  # smallest base + 2 pi n > after
            return base + two_pi * math.floor((after - base) / two_pi + 1.0)

        # segments (start, mode, y at start): mode 0 hold, +1 / -1 tracking up / down
        t_last = float(t[-1]) if t.size else 0.0
        segs = []
        tc, yc, mode = 0.0, 0.0, 0
        while tc <= t_last:
            segs.append((tc, mode, yc))
            th = om * tc
            if mode == 0:
                cands = []
                c_up, c_dn = (yc + w) / a, (yc - w) / a
                if abs(c_up) <= 1.0:
                    cands.append((next_theta(math.asin(c_up), th), 1))
                if abs(c_dn) <= 1.0:
                    cands.append((next_theta(math.pi - math.asin(c_dn), th), -1))
                if not cands:
                    break  # holds for ever
                th_new, mode_new = min(cands)
                t_new = th_new / om  # y stays the held value
            else:
                sgn = float(mode)
                c0 = yc - y_p(tc, sgn)

                def lag(tt, sgn=sgn, c0=c0, t0=tc):
                    yy = y_p(tt, sgn) + c0 * math.exp(-k * (tt - t0))
                    return sgn * (a * math.sin(om * tt) - sgn * w - yy)

                # the lag is >= 0 while x moves on in the tracking direction; it returns to 0
                # once, while x moves back: between the next extremum (or tc, if x already
                # moves back) and the extremum after it, where it is <= 0
                peak, trough = (0.5 * math.pi, 1.5 * math.pi)[:: 1 if mode > 0 else -1]
                back = sgn * math.cos(th) <= 0.0
                lo = tc if back else next_theta(peak, th) / om
                hi = next_theta(trough, om * lo) / om
                if lag(lo) <= 0.0:
                    t_new = lo
                else:
                    t_new = brentq(lag, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
                yc = y_p(t_new, sgn) + c0 * math.exp(-k * (t_new - tc))
                mode_new = 0
            if not t_new > tc:
                t_new = math.nextafter(tc, math.inf)
            tc, mode = t_new, mode_new
        starts = np.array([sg[0] for sg in segs])
        idx = np.searchsorted(starts, t, side="right") - 1
        y = np.empty(t.size)
        for j, (t0, m, y0) in enumerate(segs):
            sel = idx == j
            if not np.any(sel):
                continue
            ts = t[sel]
            if m == 0:
                y[sel] = y0
            else:
                sgn = float(m)
                c0 = y0 - y_p(t0, sgn)
                yp = a * k * (k * np.sin(om * ts) - om * np.cos(om * ts)) / kk - sgn * w
                y[sel] = yp + c0 * np.exp(-k * (ts - t0))
        return y

    def tracking_error(self, amplitude: float, omega: float, cycles: int = 3) -> float:
        """Peak deviation from the ideal backlash over the last cycle, relative to the
        amplitude, for the input ``a sin(omega t)``.

        The output is :meth:`sine_response` (exact) for the ideal dead zone and
        :meth:`respond` (LSODA) for a hardware one."""
        a = positive("amplitude", amplitude)
        w = positive("omega", omega)
        t = np.linspace(0.0, cycles * 2 * math.pi / w, cycles * 2000 + 1)
        x = a * np.sin(w * t)
        if self.deadzone is None:
            y = self.sine_response(a, w, t)
        else:
            y = self.respond(lambda tt: a * math.sin(w * tt), t)
        yi = ideal_backlash(x, self.width)
        last = t >= (cycles - 1) * 2 * math.pi / w
        return float(np.max(np.abs(y[last] - yi[last])) / a)


@dataclass(frozen=True)
class DiodeBacklash:
    """Diode-capacitor backlash with a voltage follower (Ito Fig. 17).

    A capacitor ``C`` is charged through two diodes biased at ``+-width`` from the input and
    read by a high-input-impedance voltage follower of input resistance ``R_in``:

    ``C dy/dt = i_D(x - width - y; R) - i_D(y - x - width; R) - y / R_in``.

    Ideal backlash as ``R C -> 0``, ``R_in C -> inf`` and ideal diodes; ``R_in C`` sets the
    droop while the output holds.

    Parameters
    ----------
    width : float
        Half-width (the bias), volts (> 0).
    capacitance : float
        Farads (> 0). Default 0.1 uF (assumption).
    resistance : float
        Charging resistance in series with each diode, ohms (> 0). Default 1 kilohm
        (the K2 output impedance "below 1 kilohm", Table 1).
    input_resistance : float
        Follower input resistance, ohms (> 0). Default 100 Mohm (Table 1).
    diode : Diode
        The diodes.

    References
    ----------
    Ito 1965, Section 2.3.4, Figs. 17-18; Table 1 (input and output impedance).

    Examples
    --------
    >>> db = DiodeBacklash(width=1.0)
    >>> round(db.droop_time_constant(), 3), round(db.charge_time_constant() * 1e6, 1)
    (10.0, 100.0)
    """

    width: float
    capacitance: float = 1e-7
    resistance: float = 1e3
    input_resistance: float = 1e8
    diode: Diode = field(default_factory=Diode)

    def __post_init__(self) -> None:
        positive("width", self.width)
        positive("capacitance", self.capacitance)
        positive("resistance", self.resistance)
        positive_or_inf("input_resistance", self.input_resistance)

    def droop_time_constant(self) -> float:
        """``R_in C`` in seconds."""
        return self.input_resistance * self.capacitance

    def charge_time_constant(self) -> float:
        """``R C`` in seconds."""
        return self.resistance * self.capacitance

    def respond(self, x: Callable[[float], float], t: np.ndarray, y0: float = 0.0) -> np.ndarray:
        """Output at the times ``t`` (Radau, rtol 1e-9)."""
        t = np.asarray(t, dtype=float)
        d, R, C, w, Rin = (
            self.diode,
            self.resistance,
            self.capacitance,
            self.width,
            (self.input_resistance),
        )

        def f(tt, z):
            xv, y = x(tt), z[0]
            i = d.current(xv - w - y, R) - d.current(y - xv - w, R) - y / Rin
            return [float(i) / C]

        sol = integrate(  # solve_ivp's loop, lean
            f,
            (t[0], t[-1]),
            [y0],
            SmallRadau,  # scipy's Radau algorithm in floats
            t_eval=t,
            rtol=1e-9,
            atol=1e-10,
            max_step=(t[-1] - t[0]) / 2000,
            list_fun=f,
        )
        return sol.y[0]


@dataclass(frozen=True)
class VariableGainAmplifier:
    """The variable-gain amplifiers of Ito's Fig. 20 and their calibration (Fig. 21).

    Type ``"b"`` (variable feedback ratio through a potentiometer ``R`` whose wiper goes to the
    summing junction, ``R_1`` in the input and ``R_2`` in the feedback branch):
    ``G(theta) = (R_2 + (1 - theta) R) / (R_1 + theta R)``; with ``R_1 = R_2 = R = 100 k`` it
    spans 2 to 1/2 (+-6 dB, Fig. 21 curve I) and with ``R = 500 k`` 6 to 1/6 (amp. 6 of
    Fig. 51). Type ``"a"`` (the feedback resistor ``R_f`` taken from the wiper of a
    potentiometer ``R_p`` across the output, fraction ``k``):
    ``G(k) = (R_f / R_i) (1 + k (1 - k) R_p / R_f) / k``, 1 to 10 for ``k`` from 1 to 0.1 with
    ``R_i = R_f`` (high range) and 0.1 to 1 with ``R_i = 10 R_f`` (low range). The loading term
    ``k (1 - k) R_p / R_f`` is type (a)'s calibration error against the ideal dial ``1/k``.
    The finite amplifier gain multiplies either by ``A0 / (A0 + 1 + G)``.

    Parameters
    ----------
    kind : {"a", "b"}
        Circuit of Fig. 20.
    r1, r2, r : float
        Type (b) resistors, ohms (> 0).
    rf, ri, rp : float
        Type (a) resistors, ohms (> 0); ``rp`` default 10 k (assumption).
    amp : OpAmp
        The amplifier.

    References
    ----------
    Ito 1965, Section 2.4, Figs. 20-21; Part II 3.6.1 (amp. 6 of Fig. 51).

    Examples
    --------
    >>> vga = VariableGainAmplifier("b", r1=1e5, r2=1e5, r=5e5)
    >>> round(vga.gain(0.0), 6), round(vga.gain(1.0), 6)       # amp. 6: 6 and 1/6
    (6.0, 0.166667)
    """

    kind: str = "b"
    r1: float = 1e5
    r2: float = 1e5
    r: float = 1e5
    rf: float = 1e5
    ri: float = 1e5
    rp: float = 1e4
    amp: OpAmp = field(default_factory=OpAmp.ideal)

    def __post_init__(self) -> None:
        if self.kind not in ("a", "b"):
            raise ValueError(f"kind must be one of ['a', 'b'], got {self.kind!r}")
        for name in ("r1", "r2", "r", "rf", "ri", "rp"):
            positive(name, getattr(self, name))

    def gain(self, setting: float | np.ndarray) -> float | np.ndarray:
        """Closed-loop gain magnitude at the potentiometer setting (``theta`` or ``k``).

        ``setting`` lies in [0, 1] for type (b) and in (0, 1] for type (a).
        """
        s = np.asarray(setting, dtype=float)
        if self.kind == "b":
            if np.any((s < 0) | (s > 1)):
                raise ValueError("setting must lie in [0, 1] for type 'b'")
            g = (self.r2 + (1.0 - s) * self.r) / (self.r1 + s * self.r)
        else:
            if np.any((s <= 0) | (s > 1)):
                raise ValueError("setting must lie in (0, 1] for type 'a'")
            g = (self.rf / self.ri) * (1.0 + s * (1.0 - s) * self.rp / self.rf) / s
        if not self.amp.is_ideal:
            g = g * self.amp.dc_gain / (self.amp.dc_gain + 1.0 + g)
        return g if g.ndim else float(g)

    def nominal_gain(self, setting: float | np.ndarray) -> float | np.ndarray:
        """The dial's ideal calibration: linear in dB between the end gains for type (b);
        ``(R_f / R_i) / k`` for type (a)."""
        s = np.asarray(setting, dtype=float)
        if self.kind == "b":
            g0 = (self.r2 + self.r) / self.r1
            g1 = self.r2 / (self.r1 + self.r)
            g = g0 * (g1 / g0) ** s
        else:
            g = (self.rf / self.ri) / s
        return g if g.ndim else float(g)

    def calibration_error_db(self, n: int = 2001) -> float:
        """Largest ``|20 log10(G / G_nominal)|`` over the setting range (dB)."""
        s = np.linspace(0.0 if self.kind == "b" else 0.1, 1.0, int(n))
        ideal = OpAmp.ideal()
        ref = VariableGainAmplifier(
            self.kind, self.r1, self.r2, self.r, self.rf, self.ri, self.rp, ideal
        )
        g = np.asarray(ref.gain(s)) if self.amp.is_ideal else np.asarray(self.gain(s))
        return float(np.max(np.abs(20.0 * np.log10(g / np.asarray(self.nominal_gain(s))))))
