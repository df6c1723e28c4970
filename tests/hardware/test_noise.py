"""The noise generator and the narrow band-pass filter."""

from __future__ import annotations

import numpy as np
import pytest

from nlservo.hardware import (
    NarrowBandpass,
    NoiseGenerator,
    line_spectrum,
)


def test_noise_generator_rms_seed_and_hum():
    gen = NoiseGenerator(1.05, 16.0, 32000.0, hum_rms=0.1)
    fs = 256000.0
    t, v = gen.sample(1.0, fs, seed=3)
    _, v2 = gen.sample(1.0, fs, seed=3)
    np.testing.assert_array_equal(v, v2)
    quiet = NoiseGenerator(1.05, 16.0, 32000.0)
    _, q = quiet.sample(1.0, fs, seed=3)
    assert np.std(q) == pytest.approx(1.05, rel=1e-12)
    bp = NarrowBandpass(80.0, q=10.0)
    fa, _, hum_db = line_spectrum(bp.apply(v, fs)[::32], fs / 32, 60.0, nperseg=4000)
    _, _, quiet_db = line_spectrum(bp.apply(q, fs)[::32], fs / 32, 60.0, nperseg=4000)
    assert hum_db > 15.0 > 5.0 > quiet_db
    with pytest.raises(ValueError, match="fs"):
        gen.sample(0.1, fs=1000.0)
    with pytest.raises(ValueError, match="high_hz"):
        NoiseGenerator(1.0, 100.0, 10.0)


def test_bandpass_gain_against_filter():
    bp = NarrowBandpass(80.0, q=10.0)
    fs = 32000.0
    t = np.arange(int(4 * fs)) / fs
    for f in (60.0, 80.0, 100.0):
        y = bp.apply(np.sin(2 * np.pi * f * t), fs)
        amp = np.max(np.abs(y[t > 2.0]))
        assert amp == pytest.approx(bp.gain(f), rel=2e-3)
