"""The noise generator of Ito 2.5 and the narrow band-pass filter used to show its hum.

A gas-filled 6D4 tube gives a flat spectrum between the amplifier's 3 dB points (16 c/s and
32 kc/s, 1.05 V rms, Ito 2.5). With the heater on a.c., 60 c/s hum is induced; Ito shows it by
passing the noise through a very narrow band-pass filter centred at 80 c/s with the
oscilloscope triggered from the line (Fig. 23). The amplifier's band edges are modelled as
first-order (single RC coupling and a single dominant high-frequency pole, assumption), the
filter as a second-order resonator of quality factor ``q`` (assumption: the thesis says "very
narrow"; its Fig. A response is lost).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from .._validate import nonnegative, positive

__all__ = ["NoiseGenerator", "NarrowBandpass", "line_spectrum"]


@dataclass(frozen=True)
class NoiseGenerator:
    """Band-limited Gaussian noise with optional mains hum (Ito 2.5, Figs. 22-23).

    White Gaussian samples (seeded) pass a band-pass of ``order`` poles at each edge
    (Butterworth, 3 dB points ``low_hz`` and ``high_hz``) and are scaled to ``rms``; a hum
    sinusoid of ``hum_rms`` at ``hum_hz`` (and its harmonics ``hum_harmonics``, each
    1/k of the fundamental amplitude) is added.

    Parameters
    ----------
    rms : float
        Noise rms, volts (> 0).
    low_hz, high_hz : float
        3 dB points (0 < low < high).
    hum_rms : float
        Hum rms, volts (>= 0); 0 models the d.c. heater supply.
    hum_hz : float
        Mains frequency (> 0).
    hum_harmonics : int
        Number of hum harmonics including the fundamental (>= 1).
    order : int
        Poles per band edge (>= 1).

    References
    ----------
    Ito 1965, Section 2.5, Figs. 22-23.

    Examples
    --------
    >>> gen = NoiseGenerator(rms=1.05, low_hz=16.0, high_hz=32000.0)
    >>> t, v = gen.sample(0.5, fs=256000.0, seed=1)
    >>> round(float(np.std(v)), 2)
    1.05
    """

    rms: float
    low_hz: float
    high_hz: float
    hum_rms: float = 0.0
    hum_hz: float = 60.0
    hum_harmonics: int = 1
    order: int = 1

    def __post_init__(self) -> None:
        positive("rms", self.rms)
        positive("low_hz", self.low_hz)
        if not (float(self.high_hz) > float(self.low_hz)):
            raise ValueError(f"high_hz must exceed low_hz = {self.low_hz!r}, got {self.high_hz!r}")
        nonnegative("hum_rms", self.hum_rms)
        positive("hum_hz", self.hum_hz)
        if int(self.hum_harmonics) < 1:
            raise ValueError(f"hum_harmonics must be >= 1, got {self.hum_harmonics!r}")
        if int(self.order) < 1:
            raise ValueError(f"order must be >= 1, got {self.order!r}")

    @classmethod
    def ito(cls, heater: str = "ac", hum_rms: float = 0.1) -> NoiseGenerator:
        """Ito's generator from the quoted values; ``heater="dc"`` removes the hum.

        ``hum_rms`` (default 0.1 V, i.e. -20 dB below the noise) is an assumption: the thesis
        gives no hum level, only that it "could not be suppressed to a reasonably low level".
        """
        from ..data import quoted

        if heater not in ("ac", "dc"):
            raise ValueError(f"heater must be one of ['ac', 'dc'], got {heater!r}")
        return cls(
            rms=quoted("i65.noise_rms_volts"),
            low_hz=quoted("i65.noise_low_hz"),
            high_hz=quoted("i65.noise_high_hz"),
            hum_rms=hum_rms if heater == "ac" else 0.0,
            hum_hz=quoted("i65.hum_hz"),
        )

    def sample(self, duration: float, fs: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Sampled output ``(t, v)`` of length ``duration`` seconds at ``fs`` samples/s.

        ``fs`` must exceed ``2 high_hz``. The band-pass is run over a lead-in of ten
        low-edge time constants that is then discarded, so the output is stationary.
        """
        positive("duration", duration)
        fs = positive("fs", fs)
        if fs <= 2.0 * self.high_hz:
            raise ValueError(f"fs must exceed 2 high_hz = {2 * self.high_hz!r}, got {fs!r}")
        rng = np.random.default_rng(seed)
        n = int(round(duration * fs))
        lead = int(math.ceil(10.0 / (2 * math.pi * self.low_hz) * fs))
        white = rng.standard_normal(n + lead)
        sos = signal.butter(
            int(self.order), [self.low_hz, self.high_hz], btype="bandpass", fs=fs, output="sos"
        )
        v = signal.sosfilt(sos, white)[lead:]
        v = v * (self.rms / np.std(v))
        t = np.arange(n) / fs
        if self.hum_rms > 0:
            amp = self.hum_rms * math.sqrt(2.0)
            phase = rng.uniform(0, 2 * np.pi)
            for k in range(1, int(self.hum_harmonics) + 1):
                v = v + (amp / k) * np.sin(2 * np.pi * k * self.hum_hz * t + phase)
        return t, v


@dataclass(frozen=True)
class NarrowBandpass:
    """Second-order resonant band-pass ``H(s) = (w0/q) s / (s^2 + (w0/q) s + w0^2)``.

    Parameters
    ----------
    center_hz : float
        Centre frequency (> 0); Ito: 80 c/s.
    q : float
        Quality factor (> 0); assumption 10 ("very narrow").

    References
    ----------
    Ito 1965, Section 2.5, Fig. 23 and Fig. A.

    Examples
    --------
    >>> bp = NarrowBandpass(80.0, q=10.0)
    >>> round(bp.gain(80.0), 6), round(bp.gain(60.0), 3)
    (1.0, 0.169)
    """

    center_hz: float
    q: float = 10.0

    def __post_init__(self) -> None:
        positive("center_hz", self.center_hz)
        positive("q", self.q)

    def gain(self, f: float | np.ndarray) -> float | np.ndarray:
        """``|H(j 2 pi f)| = 1 / sqrt(1 + q^2 (f/f0 - f0/f)^2)``."""
        f = np.asarray(f, dtype=float)
        r = f / self.center_hz
        g = 1.0 / np.sqrt(1.0 + self.q**2 * (r - 1.0 / r) ** 2)
        return g if g.ndim else float(g)

    def noise_bandwidth_hz(self) -> float:
        """Equivalent noise bandwidth ``(pi/2) f0 / q`` in c/s."""
        return 0.5 * math.pi * self.center_hz / self.q

    def apply(self, v: np.ndarray, fs: float) -> np.ndarray:
        """Filter samples ``v`` taken at ``fs`` (bilinear transform, pre-warped at f0)."""
        fs = positive("fs", fs)
        # pre-warp the centre so that the digital filter peaks exactly at f0
        w0 = 2.0 * fs * math.tan(math.pi * self.center_hz / fs)
        b, a = signal.bilinear([w0 / self.q, 0.0], [1.0, w0 / self.q, w0 * w0], fs=fs)
        return signal.lfilter(b, a, np.asarray(v, dtype=float))


def line_spectrum(
    v: np.ndarray, fs: float, line_hz: float, nperseg: int | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Welch spectrum and the height of a spectral line above the local floor.

    Parameters
    ----------
    v : ndarray
        Samples.
    fs : float
        Sampling rate (> 0).
    line_hz : float
        Frequency of the line (> 0).
    nperseg : int, optional
        Welch segment length (default: 1 s of data, at least 256 samples).

    Returns
    -------
    f, psd : ndarray
        Frequencies and one-sided power spectral density (V^2/Hz).
    excess_db : float
        ``10 log10(psd(line) / median psd in line +- 10 bins excluding +-2 bins)``.

    References
    ----------
    Ito 1965, Section 2.5, Fig. 23.

    Examples
    --------
    >>> fs = 4000.0
    >>> t = np.arange(40000) / fs
    >>> v = np.random.default_rng(0).standard_normal(t.size) + np.sin(2 * np.pi * 60 * t)
    >>> f, p, excess = line_spectrum(v, fs, 60.0)
    >>> excess > 20
    True
    """
    fs = positive("fs", fs)
    positive("line_hz", line_hz)
    v = np.asarray(v, dtype=float)
    if nperseg is None:
        nperseg = max(256, min(v.size, int(fs)))
    f, p = signal.welch(v, fs=fs, nperseg=nperseg)
    k = int(np.argmin(np.abs(f - line_hz)))
    idx = [j for j in range(k - 10, k + 11) if 0 <= j < f.size and abs(j - k) > 2]
    floor = float(np.median(p[idx]))
    return f, p, 10.0 * math.log10(float(p[k]) / floor)
