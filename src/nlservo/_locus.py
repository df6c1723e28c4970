"""Ito's modified frequency response locus (Part II): A(j lambda)_beta, critical functions, cases.

The method (Ito 1965, Eqs. 101-150; Atherton's idea, close to Tsypkin's) assumes the output
waveform of the nonlinearity, a rectangular wave with unknown switching angles, computes the
plant output as a Fourier series, and imposes the switching conditions on the element input
``e_i = r - c`` at the switching instants. Dividing by the fundamental gives the *modified
frequency response* ``A(j lambda)_beta`` (``lambda = omega T``), to be equated with the
*critical function* ``C(beta)`` of the element.

Every quantity reduces to three plant "kernels", functions of the angle x at a given lambda:

    Sigma_R(x)  = sum_n Re G(j n omega) sin(n x) / n
    Sigma_I(x)  = sum_n Im G(j n omega) cos(n x) / n
    Sigma_R'(x) = sum_n Re G(j n omega) cos(n x)

computed three ways: the direct series, Ito's closed forms (Appendix II; his two plants only)
and, for any state-space plant, the exact periodic response to a sawtooth through matrix
exponentials (:mod:`nlservo._periodic`): the sawtooth ``(1/pi) sum sin(n theta)/n`` has the AC
response ``y(theta) = (Sigma_R(theta) + Sigma_I(theta)) / pi``.

Re-derived relations (the OCR of Eqs. 104-150 is garbled; signs follow from e_i = r - c):

two switchings (output +1 on |theta| < beta, -1 elsewhere):
    Re A = Sigma_R(2 beta) / sin(2 beta),  Im A = (Sigma_I(0) - Sigma_I(2 beta)) / (2 sin^2 beta)
four switchings (+1 on |theta| < beta1, -1 on |theta - pi| < beta2, 0 elsewhere):
    Re A = [Sigma_R(2b1)/2 + Sigma_R(2b2)/2 + Sigma_R(pi - b1 - b2)] / ((sin b1 + sin b2)(cos b1 + cos b2))
    Im A = [Sigma_I(0) - Sigma_I(2b1)/2 - Sigma_I(2b2)/2 - Sigma_I(pi - b1 + b2) + Sigma_I(pi - b1 - b2)]
           / (sin b1 + sin b2)^2
"""

from __future__ import annotations

import math

import control
import numpy as np
import scipy.signal
from scipy.optimize import brentq
from scipy.optimize.elementwise import find_root

from ._elements import Element, Relay, Saturation
from ._locus_series import ito_cosine_sum, ito_sine_sum
from ._lti import StateSpaceData, as_state_space
from ._periodic import InputSegment, periodic_ac_response
from ._types import Plant
from ._validate import positive

__all__ = [
    "modified_frequency_response",
    "critical_function",
    "output_fourier_coefficients",
    "relay_first_order",
    "relay_first_order_frequency",
    "two_switching_relations",
    "dead_zone_relations",
    "saturation_relations",
    "ito_plant",
]

# The internal interface nlservo._oscillation builds on (not re-exported by nlservo):
# LocusKernels (the kernels of a plant), two_switching_locus and four_switching_locus,
# saturation_segments (the saturation input over a period) and first_root.

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_SCAN_BLOCK = 64  # pairs of angles per batched scan in dead_zone_relations (closed forms)
_SINGULAR_BAND = 5e-6  # |pi - (beta1 + beta2)| below which the thesis' limit (Eq. 144) is used


# --------------------------------------------------------------------------------------------
# helpers
def ito_plant(plant: Plant) -> tuple[str, float, float] | None:
    """Recognise Ito's two plants: ``("first", K, T)`` for K/(1+sT), ``("nmp", K, T)`` for
    K(1-sT)/(1+sT)^2, else None.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace

    Returns
    -------
    tuple or None

    References
    ----------
    Ito 1965, Sections 3.2-3.5 (Eqs. 152, 163-164).

    Examples
    --------
    >>> import control
    >>> ito_plant(control.tf([-2.0, 2.0], [1.0, 2.0, 1.0]))
    ('nmp', 2.0, 1.0)
    >>> ito_plant(control.tf([1.0], [1.0, 1.0, 0.0])) is None
    True
    """
    try:
        tf = control.tf(plant)
    except Exception:  # pragma: no cover - as_state_space gives the clear error
        return None
    if tf.ninputs != 1 or tf.noutputs != 1 or tf.dt not in (0, None):
        return None
    num = np.trim_zeros(np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float), "f")
    den = np.trim_zeros(np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float), "f")
    if den.size == 0 or num.size == 0 or den[-1] == 0:
        return None
    num, den = num / den[-1], den / den[-1]  # normalise the constant term of den to 1
    if den.size == 2 and num.size == 1 and den[0] > 0:
        return ("first", float(num[0]), float(den[0]))
    if den.size == 3 and num.size == 2 and den[0] > 0:
        T = 0.5 * den[1]
        if T > 0 and abs(den[0] - T * T) <= 1e-12 * T * T:
            K = float(num[1])
            if K != 0 and abs(num[0] + K * T) <= 1e-12 * abs(K * T):
                return ("nmp", K, float(T))
    return None


def _angles(name: str, value: object, lo: float, hi: float) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= lo) or np.any(arr >= hi):
        raise ValueError(f"{name} must lie in the open interval ({lo:g}, {hi:.6g}) (radians)")
    return arr


def _lams(lam: object) -> np.ndarray:
    arr = np.asarray(lam, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError("lam must be finite and > 0 (lam = omega T)")
    return arr


def _freq_response(ss: StateSpaceData, w: np.ndarray) -> np.ndarray:
    """G(j w) for an array of w (any shape), from the transfer-function polynomials."""
    w = np.asarray(w, dtype=float)
    num, den = scipy.signal.ss2tf(ss.A, ss.B.reshape(-1, 1), ss.C.reshape(1, -1), [[ss.D]])
    s = 1j * w
    return np.polyval(num[0], s) / np.polyval(den, s)


def _gain_bounds(ss: StateSpaceData) -> tuple[float, float]:
    """(c, a) with |Re G(jw)| <= c a / (w^2 - a^2), |Im G(jw)| <= c w / (w^2 - a^2), w > a."""
    return float(np.linalg.norm(ss.C) * np.linalg.norm(ss.B)), float(np.linalg.norm(ss.A, 2))


# --------------------------------------------------------------------------------------------
# kernels
def _kernels_closed(kind: str, K: float, lam: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, ...]:
    if kind == "first":
        SR = K * ito_sine_sum(-1, 1, lam, x)
        SI = -K * lam * ito_cosine_sum(0, 1, lam, x)
        dSR = K * ito_cosine_sum(0, 1, lam, x)
    else:
        c01 = ito_cosine_sum(0, 1, lam, x)
        c22 = ito_cosine_sum(2, 2, lam, x)
        SR = K * (ito_sine_sum(-1, 1, lam, x) - 4 * lam**2 * ito_sine_sum(1, 2, lam, x))
        SI = -K * lam * (3 * c01 - 4 * lam**2 * c22)
        dSR = K * (c01 - 4 * lam**2 * c22)
    return SR, SI, dSR


def _kernels_expm(
    ss: StateSpaceData, omega: np.ndarray, xs: list[np.ndarray]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Kernels at several angle arrays (each broadcast with omega) from one periodic solve per
    unique omega: the exact AC response to the sawtooth, y(theta), gives
    Sigma_R(x) = (pi/2)(y(x) - y(2 pi - x)), Sigma_I(x) = (pi/2)(y(x) + y(2 pi - x)),
    Sigma_R'(x) = (pi/2)(y'(x) + y'(2 pi - x))."""
    shape = np.broadcast_shapes(np.shape(omega), *(np.shape(x) for x in xs))
    w = np.broadcast_to(omega, shape).reshape(-1)
    xr = [np.mod(np.broadcast_to(x, shape).reshape(-1), _TWO_PI) for x in xs]
    uniq, inv = np.unique(w, return_inverse=True)
    order = np.argsort(inv, kind="stable")
    counts = np.bincount(inv, minlength=uniq.size)
    width = int(counts.max()) if counts.size else 0
    slot = np.empty(w.size, dtype=int)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot[order] = np.arange(w.size) - np.repeat(offsets, counts)
    nx = len(xs)
    theta = np.zeros((uniq.size, 2 * nx * width))
    for k, x in enumerate(xr):
        theta[inv, 2 * k * width + slot] = x
        theta[inv, (2 * k + 1) * width + slot] = _TWO_PI - x  # x = 0 -> 2 pi (left limit)
    seg = [InputSegment(0.0, _TWO_PI, c0=0.5, c1=-1.0 / _TWO_PI)]
    y, dy, _ = periodic_ac_response(ss, uniq, seg, theta)
    out = []
    for k in range(nx):
        yp = y[inv, 2 * k * width + slot]
        ym = y[inv, (2 * k + 1) * width + slot]
        dp = dy[inv, 2 * k * width + slot]
        dm = dy[inv, (2 * k + 1) * width + slot]
        out.append(
            (
                (0.5 * _PI * (yp - ym)).reshape(shape),
                (0.5 * _PI * (yp + ym)).reshape(shape),
                (0.5 * _PI * (dp + dm)).reshape(shape),
            )
        )
    return out


class LocusKernels:
    def __init__(self, plant: Plant, T: float, method: str) -> None:
        self.ss = as_state_space(plant)
        self.T = positive("T", T)
        ito = ito_plant(plant)
        if method == "auto":
            method = "closed" if ito is not None else "expm"
        if method == "closed" and ito is None:
            raise ValueError(
                "method='closed' needs one of Ito's plants, K/(1+sT) or K(1-sT)/(1+sT)^2 "
                "(Appendix II sums); use method='expm' for any other plant"
            )
        if method not in ("closed", "expm"):
            raise ValueError(f"method must be 'auto', 'closed', 'expm' or 'series', got {method!r}")
        self.method = method
        self.ito = ito
        # relative accuracy of Sigma_R near its zeros: the closed forms keep it, the sawtooth
        # response (a difference of O(1) values) does not
        self.band = 0.0 if method == "closed" else _SINGULAR_BAND

    def many(self, lam: np.ndarray, *xs: np.ndarray) -> list[tuple[np.ndarray, ...]]:
        lam = np.asarray(lam, float)
        if self.method == "closed":
            kind, K, Tp = self.ito  # type: ignore[misc]
            out = []
            for x in xs:
                lb, xb = np.broadcast_arrays(lam * Tp / self.T, np.asarray(x, float))
                out.append(_kernels_closed(kind, K, lb, xb))
            return out
        return _kernels_expm(self.ss, lam / self.T, [np.asarray(x, float) for x in xs])

    def __call__(self, lam: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, ...]:
        return self.many(lam, x)[0]

    def rho_inf(self, lam: np.ndarray) -> np.ndarray:
        """lim n^2 Re G(j n omega): the 1/n^2 tail of Re G_n that makes Sigma_R'(x) ~ |x|."""
        lam = np.asarray(lam, float)
        if self.method == "closed":
            kind, K, Tp = self.ito  # type: ignore[misc]
            lp = lam * Tp / self.T
            return (K if kind == "first" else -3.0 * K) / lp**2
        omega = lam / self.T
        return -float(self.ss.C @ self.ss.A @ self.ss.B) / omega**2

    def dc_gain(self) -> float:
        return self.ss.dc_gain()


def _ratio_sin(n: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sin(n x) / sin(x), equal to its limit at x = k pi (stable near there)."""
    k = np.round(x / _PI)
    e = x - k * _PI
    sign = np.where(np.mod(k * (n - 1), 2) == 0, 1.0, -1.0)
    return sign * n * np.sinc(n * e / _PI) / np.sinc(e / _PI)


# --------------------------------------------------------------------------------------------
# modified frequency response
def two_switching_locus(ker: LocusKernels, lam: np.ndarray, beta: np.ndarray) -> np.ndarray:
    x = 2.0 * beta
    (SR, SIx, _), (_, SI0, _), (_, _, dpi) = ker.many(
        lam, x, np.zeros_like(x), np.full_like(x, _PI)
    )
    im = (SI0 - SIx) / (2.0 * np.sin(beta) ** 2)
    eps = _PI - x
    s = np.sin(eps)  # = sin(2 beta), from the same eps as the kernel argument
    near = np.abs(eps) <= ker.band
    with np.errstate(invalid="ignore", divide="ignore"):
        re = np.where(near, 0.0, SR / np.where(near, 1.0, s))
    # Re A at beta = pi/2: -Sigma_R'(pi) = sum (-1)^(n+1) Re G_n (limit of the quotient)
    re = np.where(near, -dpi, re)
    return re + 1j * im


def four_switching_locus(
    ker: LocusKernels, lam: np.ndarray, b1: np.ndarray, b2: np.ndarray
) -> np.ndarray:
    sig, d = b1 + b2, b1 - b2
    lam, b1, b2, sig, d = np.broadcast_arrays(lam, b1, b2, sig, d)
    k1, k2, k3, k4, k0 = ker.many(lam, 2 * b1, 2 * b2, _PI - sig, _PI - d, np.zeros_like(sig))
    SR1, SI1, _ = k1
    SR2, SI2, _ = k2
    SR3, SI3, _ = k3
    _, SI4, dp = k4
    _, SI0, dz = k0
    ssum = np.sin(b1) + np.sin(b2)
    im = (SI0 - 0.5 * SI1 - 0.5 * SI2 - SI4 + SI3) / ssum**2
    gam = _PI - sig
    near = np.abs(gam) < _SINGULAR_BAND
    den = np.where(near, 1.0, np.sin(gam) * (1 + np.cos(d)))
    re = (0.5 * SR1 + 0.5 * SR2 + SR3) / den
    # Eq. 144 (no dead time): [Sigma_R'(0) - Sigma_R'(pi - d)] / (1 + cos d), plus the first
    # correction off the line: Sigma_R'(x) = Sigma_R'(0) - rho pi |x| / 2 + O(x^2), where
    # rho = lim n^2 Re G_n, so the quotient is linear in gamma = pi - beta1 - beta2 there
    if np.any(near):
        corr = ker.rho_inf(lam) * _PI * np.abs(gam) / 4
        re = np.where(near, (dz - dp - corr) / (1 + np.cos(d)), re)
    return re + 1j * im


def saturation_segments(beta: float, level: float = 1.0) -> list[InputSegment]:
    """Clipped cosine of unit slope and corner: +1 for |theta| < beta, cos(theta)/cos(beta) ..."""
    cb = math.cos(beta)
    return [
        InputSegment(-beta, beta, c0=level),
        InputSegment(beta, _PI - beta, c2=level / cb),
        InputSegment(_PI - beta, _PI + beta, c0=-level),
        InputSegment(_PI + beta, _TWO_PI - beta, c2=level / cb),
    ]


def _saturation_a1(beta: np.ndarray) -> np.ndarray:
    alpha = 0.5 * _PI - beta
    return (2 * alpha + np.sin(2 * alpha)) / (_PI * np.sin(alpha))


def _saturation_expm(ss: StateSpaceData, omega: np.ndarray, beta: np.ndarray) -> np.ndarray:
    out = np.empty(omega.shape, dtype=complex)
    for b in np.unique(beta):
        sel = beta == b
        segs = saturation_segments(float(b))
        th = np.broadcast_to(np.array([-b, b]), (np.count_nonzero(sel), 2))
        y, _, _ = periodic_ac_response(ss, omega[sel], segs, th)
        S1, S2 = y[:, 0], y[:, 1]
        a1 = _saturation_a1(np.asarray(b))
        out[sel] = (S1 + S2) / (2 * a1 * math.cos(b)) + 1j * (S1 - S2) / (2 * a1 * math.sin(b))
    return out


def output_fourier_coefficients(
    waveform: str,
    n: int | np.ndarray,
    beta: float,
    beta2: float | None = None,
    h: float = 1.0,
) -> np.ndarray:
    """Fourier cosine coefficients a_n of the assumed element outputs (Appendix III).

    Parameters
    ----------
    waveform : {"relay", "saturation"}
        ``"relay"``: +h for ``|theta| < beta``, -h elsewhere (two switchings) or, with
        ``beta2``, +h for ``|theta| < beta``, -h for ``|theta - pi| < beta2`` and 0 elsewhere
        (four switchings, the on-off with dead zone). ``"saturation"``: the clipped cosine, h
        for ``|theta| < beta``, ``h cos(theta)/cos(beta)`` up to ``pi - beta``, odd about
        ``pi/2`` (Ito's clipping angle is ``alpha = pi/2 - beta``).
    n : int or array_like of int
        Harmonic numbers (>= 1).
    beta, beta2 : float
        Switching angles (rad).
    h : float
        Output level.

    Returns
    -------
    ndarray
        ``a_n`` with ``e_o = a_0 + sum a_n cos(n theta)``:
        two switchings ``4 h sin(n beta) / (n pi)`` (Ito p. 22); four switchings
        ``2 h [sin(n beta1) - (-1)^n sin(n beta2)] / (n pi)``; saturation, odd n only,
        ``(2h / (n pi)) sin(n pi/2) / sin(alpha) [sin((n+1) alpha)/(n+1) + sin((n-1) alpha)/(n-1)]``
        (Eq. 192, the n = 1 bracket being ``sin(2 alpha)/2 + alpha``).

    Raises
    ------
    ValueError
        On a bad waveform name, harmonic number or angle.

    References
    ----------
    Ito 1965, Appendix III and Eqs. 112, 192.

    Examples
    --------
    >>> import math
    >>> a1 = output_fourier_coefficients("relay", 1, math.pi / 2)   # square wave: 4h/pi
    >>> bool(abs(a1[0] - 4 / math.pi) < 1e-15)
    True
    """
    n_arr = np.atleast_1d(np.asarray(n))
    if n_arr.dtype.kind not in "iu" or np.any(n_arr < 1):
        raise ValueError("n must be integers >= 1 (harmonic numbers)")
    nn = n_arr.astype(float)
    h = positive("h", h)
    if waveform == "relay":
        if beta2 is None:
            b = float(_angles("beta", beta, 0.0, _PI))
            return 4 * h * np.sin(nn * b) / (nn * _PI)
        b1 = float(_angles("beta", beta, 0.0, _PI))
        b2 = float(_angles("beta2", beta2, 0.0, _PI))
        if b1 + b2 > _PI:
            raise ValueError("beta + beta2 must be <= pi (the pulses must not overlap)")
        sgn = np.where(n_arr % 2 == 0, 1.0, -1.0)
        return 2 * h * (np.sin(nn * b1) - sgn * np.sin(nn * b2)) / (nn * _PI)
    if waveform == "saturation":
        b = float(_angles("beta", beta, 0.0, 0.5 * _PI))
        al = 0.5 * _PI - b
        with np.errstate(invalid="ignore", divide="ignore"):
            second = np.where(nn == 1, al, np.sin((nn - 1) * al) / np.where(nn == 1, 1, nn - 1))
        bracket = np.sin((nn + 1) * al) / (nn + 1) + second
        return 2 * h / (nn * _PI) * np.sin(nn * _PI / 2) / math.sin(al) * bracket
    raise ValueError(f"waveform must be 'relay' or 'saturation', got {waveform!r}")


def _series(
    ss: StateSpaceData,
    omega: np.ndarray,
    beta: np.ndarray,
    beta2: np.ndarray | None,
    waveform: str,
    nterms: int,
) -> tuple[np.ndarray, np.ndarray]:
    c, a = _gain_bounds(ss)
    N = max(int(nterms), int(math.ceil(2 * a / float(np.min(omega)))) + 1)
    flat = [np.asarray(v, float).reshape(-1) for v in (omega, beta)]
    flat_b2 = None if beta2 is None else np.asarray(beta2, float).reshape(-1)
    re_tot = np.zeros(flat[0].size)
    im_tot = np.zeros(flat[0].size)
    chunk = max(1, min(N, 1_000_000 // max(1, flat[0].size)))
    # G(j n w) depends on w only: evaluated once per distinct w (a grid of lambda x beta
    # repeats each w for every beta), then spread over the rows (the same values)
    w_u, w_inv = np.unique(flat[0], return_inverse=True)
    # likewise the weights depend on the angles only: once per distinct (beta, beta2)
    keys = flat[1][:, None] if flat_b2 is None else np.stack([flat[1], flat_b2], axis=1)
    b_u, b_inv = np.unique(keys, axis=0, return_inverse=True)
    b_inv = b_inv.reshape(-1)
    for start in range(1, N + 1, chunk):
        n = np.arange(start, min(N, start + chunk - 1) + 1, dtype=float)[None, :]
        G = _freq_response(ss, n * w_u[:, None])[w_inv]
        b = b_u[:, 0:1]
        if waveform == "saturation":
            odd = (n % 2 == 1).astype(float)
            al = 0.5 * _PI - b
            second = np.where(n == 1, al, np.sin((n - 1) * al) / np.where(n == 1, 1, n - 1))
            an = (
                2 / (n * _PI) * np.sin(n * _PI / 2) / np.sin(al)
                * (np.sin((n + 1) * al) / (n + 1) + second)
            )  # fmt: skip
            ratio = an / _saturation_a1(b)
            re_w = odd * ratio * np.cos(n * b) / np.cos(b)
            im_w = odd * ratio * _ratio_sin(n, b)
        elif flat_b2 is None:
            re_w = _ratio_sin(n, 2 * b) / n
            im_w = (np.sin(n * b) / np.sin(b)) ** 2 / n
        else:
            b2 = b_u[:, 1:2]
            sig, d = b + b2, b - b2
            alt = np.where(n % 2 == 0, 1.0, -1.0)
            re_w = _ratio_sin(n, sig) * (np.cos(n * d) - alt) / (n * (1 + np.cos(d)))
            im_w = (np.sin(n * b) - alt * np.sin(n * b2)) ** 2 / (n * (np.sin(b) + np.sin(b2)) ** 2)
        re_tot += np.sum(G.real * re_w[b_inv], axis=1)
        im_tot += np.sum(G.imag * im_w[b_inv], axis=1)
    w0 = flat[0]
    b = flat[1]
    re_tail_g = 2 * c * a / (w0**2 * N)  # sum_{n>N} 2 c a / (n w)^2
    im_tail_g = 2 * c / (w0 * N)  # sum_{n>N} 2 c / (n^2 w) (with the 1/n of the weight)
    if waveform == "saturation":
        al = 0.5 * _PI - b
        amax = 4 / (_PI * np.sin(al) * _saturation_a1(b))
        bound = amax * (re_tail_g / np.cos(b) + im_tail_g)
    elif flat_b2 is None:
        bound = re_tail_g + im_tail_g / np.sin(b) ** 2
    else:
        b2 = flat_b2
        bound = 2 * re_tail_g / (1 + np.cos(b - b2)) + 4 * im_tail_g / (np.sin(b) + np.sin(b2)) ** 2
    shape = np.shape(omega)
    return (re_tot + 1j * im_tot).reshape(shape), bound.reshape(shape)


def modified_frequency_response(
    plant: Plant,
    lam: float | np.ndarray,
    beta: float | np.ndarray,
    beta2: float | np.ndarray | None = None,
    *,
    T: float = 1.0,
    waveform: str = "relay",
    method: str = "auto",
    nterms: int = 20_000,
    return_bound: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Ito's modified frequency response ``A(j lambda)_beta`` of a plant.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Strictly proper SISO plant, gain included (Ito moves K into the element; pass the plant
        with K = 1 to get his normalisation).
    lam : float or array_like
        ``lambda = omega T`` (> 0).
    beta : float or array_like
        Switching angle. Two switchings (``beta2`` None): half-width of the +h interval,
        in (0, pi). Four switchings: half-width ``beta1`` of the +h pulse. Saturation: half-width
        of each saturated interval, in (0, pi/2) (Ito's clipping angle is ``alpha = pi/2 - beta``).
    beta2 : float or array_like, optional
        Half-width of the -h pulse (four switchings); ``beta + beta2 <= pi``.
    T : float
        The time constant that normalises the frequency, ``omega = lam / T`` (> 0).
    waveform : {"relay", "saturation"}
        The assumed element output (rectangular wave or clipped sinusoid).
    method : {"auto", "closed", "expm", "series"}
        ``"closed"``: Ito's Appendix II sums (his two plants, rectangular waves only);
        ``"expm"``: the exact periodic response through matrix exponentials (any plant);
        ``"series"``: the direct truncated series of Eqs. 113-114, 139-140, 187-188;
        ``"auto"``: closed where available, else expm.
    nterms : int
        Terms of the direct series (method "series").
    return_bound : bool
        With method "series", also return a bound on the truncation error of the real and of
        the imaginary part.

    Returns
    -------
    ndarray of complex
        ``Re A + j Im A`` broadcast over ``lam``, ``beta`` (and ``beta2``); with ``return_bound``
        the pair ``(A, bound)``.

    Raises
    ------
    ValueError
        On angles outside their ranges, ``lam <= 0``, an unknown method or waveform, or
        ``method="closed"`` for a plant Ito did not sum.

    Notes
    -----
    At the singular angles the thesis' limits are used: two switchings at ``beta = pi/2``,
    ``Re A = sum (-1)^(n+1) Re G_n``; four switchings on the line ``beta1 + beta2 = pi`` (no
    dead time), Eq. 144, ``Re A = sum (sin n beta / sin beta)^2 Re G_n`` (and Eq. 150 at
    ``beta1 = beta2 = pi/2``); near them the direct quotient loses about
    ``1e-16 / |pi - beta1 - beta2|`` relative, and within 5e-6 of the line the limit is used.

    References
    ----------
    Ito 1965, Eqs. 110-114 (two switchings), 139-150 (four switchings and their limits),
    165-171, 178-181, 184-185 (his plants), 187-191 (saturation) and Appendix II.

    Examples
    --------
    On-off with hysteresis, K/(1+sT): ``Im A = -K lam sum sin^2(n beta)/sin^2(beta)/(1+n^2 lam^2)``;
    at ``beta = pi/2`` this is ``-(pi/4) tanh(pi/(2 lam))`` (Eq. 160 with r = 0):

    >>> import control, math
    >>> G = control.tf([1.0], [1.0, 1.0])
    >>> A = modified_frequency_response(G, 0.8, math.pi / 2)
    >>> bool(abs(A.imag + math.pi / 4 * math.tanh(math.pi / 1.6)) < 1e-14)
    True
    >>> B = modified_frequency_response(G, 0.8, math.pi / 2, method="expm")
    >>> bool(abs(A - B) < 1e-12)
    True
    """
    lam_a = _lams(lam)
    if waveform not in ("relay", "saturation"):
        raise ValueError(f"waveform must be 'relay' or 'saturation', got {waveform!r}")
    if waveform == "saturation":
        if beta2 is not None:
            raise ValueError("beta2 is not used with waveform='saturation' (symmetric case only)")
        beta_a = _angles("beta", beta, 0.0, 0.5 * _PI)
        b2_a = None
    else:
        beta_a = _angles("beta", beta, 0.0, _PI)
        b2_a = None if beta2 is None else _angles("beta2", beta2, 0.0, _PI)
    if b2_a is None:
        lam_b, beta_b = np.broadcast_arrays(lam_a, beta_a)
        b2_b = None
    else:
        lam_b, beta_b, b2_b = np.broadcast_arrays(lam_a, beta_a, b2_a)
        if np.any(beta_b + b2_b > _PI * (1 + 1e-15)):
            raise ValueError("beta + beta2 must be <= pi (the two pulses must not overlap)")
    T = positive("T", T)
    if method == "series":
        ss = as_state_space(plant)
        A, bound = _series(ss, lam_b / T, beta_b, b2_b, waveform, nterms)
        return (A, bound) if return_bound else A
    if return_bound:
        raise ValueError("return_bound is only available with method='series'")
    if waveform == "saturation":
        if method == "closed":
            raise ValueError(
                "method='closed' is not available for the saturation waveform (Ito evaluated "
                "Eqs. 193-194 by computer); use 'expm' or 'series'"
            )
        if method not in ("auto", "expm"):
            raise ValueError(f"method must be 'auto', 'closed', 'expm' or 'series', got {method!r}")
        ss = as_state_space(plant)
        return _saturation_expm(ss, (lam_b / T).astype(float), beta_b.astype(float))
    ker = LocusKernels(plant, T, method)
    if b2_b is None:
        return two_switching_locus(ker, lam_b.astype(float), beta_b.astype(float))
    return four_switching_locus(ker, lam_b.astype(float), beta_b.astype(float), b2_b.astype(float))


# --------------------------------------------------------------------------------------------
# critical functions (Appendix I, in the switching angles)
def critical_function(
    element: Element,
    beta: float | np.ndarray,
    beta2: float | np.ndarray | None = None,
    *,
    r_i: float = 0.0,
    mode: str = "normal",
) -> np.ndarray:
    """Ito's critical function ``C(beta)`` of an element, to be equated with ``A(j lambda)_beta``.

    Parameters
    ----------
    element : Relay or Saturation
        The nonlinearity. A :class:`Relay` without dead zone uses two switchings; with a dead
        zone, four (``mode="normal"``) or two (``mode="limping"``: output 0 and +h).
    beta, beta2 : float or array_like
        Switching angles as in :func:`modified_frequency_response`.
    r_i : float
        Mean of the element input (the d.c. component ``r_i`` of Eq. 103); used by the two-
        switching forms.
    mode : {"normal", "limping"}
        Oscillation mode of a relay with dead zone.

    Returns
    -------
    ndarray of complex

    Raises
    ------
    ValueError
        For an unsupported element, angles outside their ranges, or a singular configuration
        (``sin 2 beta = 0`` with ``r_i != 0``; a dead zone with ``beta1 + beta2 = pi``).

    Notes
    -----
    Re-derived from the switching conditions (the OCR of Appendix I is partly garbled), with
    the relay switching on at ``d + D`` and off at ``d - D`` (dead zone d, hysteresis D):

    * on-off with hysteresis (App. I 1b, Eq. 116):
      ``C = pi r_i / (2 h sin 2 beta) - j pi D / (4 h sin^2 beta)``;
    * on-off with dead zone and hysteresis, four switchings (App. I 2b and 3):
      ``C = -pi d / (h (cos b1 + cos b2)(sin b1 + sin b2)) - j pi D / (h (sin b1 + sin b2)^2)``;
    * limping (output 0, +h): ``C = pi (r_i - d) / (h sin 2 beta) - j pi D / (2 h sin^2 beta)``;
    * saturation (App. I 4a, Eq. 195): ``C = -pi / (k (2 alpha + sin 2 alpha))``, slope k,
      ``alpha = pi/2 - beta`` (this is ``-1/N`` of the describing function).

    References
    ----------
    Ito 1965, Eqs. 112-116, 141, 167, 195 and Appendix I.

    Examples
    --------
    >>> import math
    >>> from nlservo import Relay
    >>> C = critical_function(Relay(1.0, hysteresis=0.2), math.pi / 2)
    >>> round(float(C.real), 12), round(float(C.imag), 12)
    (0.0, -0.157079632679)
    """
    if isinstance(element, Saturation):
        b = _angles("beta", beta, 0.0, 0.5 * _PI)
        al = 0.5 * _PI - b
        return (-_PI / (element.slope * (2 * al + np.sin(2 * al)))).astype(complex)
    if not isinstance(element, Relay):
        raise ValueError(f"element must be a Relay or a Saturation, got {type(element).__name__}")
    h, d, D = element.h, element.deadzone, element.hysteresis
    r_i = float(r_i)
    if mode not in ("normal", "limping"):
        raise ValueError(f"mode must be 'normal' or 'limping', got {mode!r}")
    if mode == "limping" and not element.has_deadzone:
        raise ValueError("mode='limping' needs a relay with a dead zone")
    if not element.has_deadzone or mode == "limping":
        b = _angles("beta", beta, 0.0, _PI)
        s2 = np.sin(2 * b)
        off = 0.0 if mode == "normal" else d
        if np.any(s2 == 0) and r_i != off:
            raise ValueError("sin(2 beta) = 0 with r_i != 0: the real part is infinite")
        fac = 2.0 if mode == "normal" else 1.0
        with np.errstate(invalid="ignore", divide="ignore"):
            re = np.where(s2 == 0, 0.0, _PI * (r_i - off) / (fac * h * s2))
        im = -_PI * D / ((4.0 if mode == "normal" else 2.0) * h * np.sin(b) ** 2)
        return re + 1j * im
    if beta2 is None:
        beta2 = beta
    b1 = _angles("beta", beta, 0.0, _PI)
    b2 = _angles("beta2", beta2, 0.0, _PI)
    cs = np.cos(b1) + np.cos(b2)
    if np.any(np.abs(cs) < 1e-300) or np.any(b1 + b2 > _PI):
        raise ValueError(
            "beta + beta2 must be < pi for a relay with dead zone (the output rests at 0 between "
            "the pulses)"
        )
    ss = np.sin(b1) + np.sin(b2)
    return -_PI * d / (h * cs * ss) - 1j * _PI * D / (h * ss**2)


# --------------------------------------------------------------------------------------------
# case 1: on-off with hysteresis and K/(1+sT), closed forms 159-161
def relay_first_order(
    lam: float | np.ndarray, beta: float | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hysteresis, d.c. input and element-input d.c. of the relay loop with K/(1+sT).

    For the on-off relay with hysteresis (output +-h, switching at +-delta) around
    ``K/(1 + sT)``, an oscillation at ``lambda = omega T`` with +h for a fraction
    ``beta / pi`` of the period needs

    * ``delta/hK = [cosh(pi/lam) - cosh((pi - 2 beta)/lam)] / sinh(pi/lam)`` (Eq. 160),
    * ``r/hK = -sinh((pi - 2 beta)/lam) / sinh(pi/lam)`` (Eq. 161, re-derived: the sign is lost
      in the OCR),
    * ``r_i/hK = 1 - sinh((pi - 2 beta)/lam)/sinh(pi/lam) - 2 beta/pi`` (Eq. 159).

    Parameters
    ----------
    lam : float or array_like
        ``lambda = omega T`` (> 0).
    beta : float or array_like
        Half-width of the +h interval, in (0, pi).

    Returns
    -------
    delta_hk, r_hk, ri_hk : ndarray
        Evaluated without overflow for small lambda:
        ``delta/hK = (1 - e^(-2p))(1 - e^(-2q)) / (1 - e^(-2(p+q)))`` with
        ``p = (pi - beta)/lam``, ``q = beta/lam``.

    Raises
    ------
    ValueError
        If ``lam <= 0`` or beta is outside (0, pi).

    References
    ----------
    Ito 1965, Eqs. 152-161 (Section 3.2).

    Examples
    --------
    At ``r = 0`` (``beta = pi/2``), ``delta/hK = tanh(pi/(2 lam))``:

    >>> import math
    >>> d, r, ri = relay_first_order(1.3, math.pi / 2)
    >>> bool(abs(d - math.tanh(math.pi / 2.6)) < 1e-15), float(r), float(ri)
    (True, 0.0, 0.0)
    """
    lam_a = _lams(lam)
    beta_a = _angles("beta", beta, 0.0, _PI)
    lam_a, beta_a = np.broadcast_arrays(lam_a, beta_a)
    p = (_PI - beta_a) / lam_a
    q = beta_a / lam_a
    delta = np.expm1(-2 * p) * np.expm1(-2 * q) / (-np.expm1(-2 * (p + q)))
    v = (_PI - 2 * beta_a) / lam_a
    u = _PI / lam_a
    # sinh(v)/sinh(u) = sign(v) e^(|v| - u) (1 - e^(-2|v|)) / (1 - e^(-2u))
    av = np.abs(v)
    ratio = np.sign(v) * np.exp(av - u) * (-np.expm1(-2 * av)) / (-np.expm1(-2 * u))
    r = 0.0 - ratio
    ri = 1.0 - ratio - 2 * beta_a / _PI
    return delta, r, ri


def relay_first_order_frequency(
    delta_hk: float | np.ndarray, r_hk: float | np.ndarray = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """The oscillation of the relay loop with K/(1+sT) in closed form: lambda and beta.

    Eliminating beta from Eqs. 160-161 (re-derived; Ito eliminates it graphically, Fig. 29):
    with ``d = delta/hK`` and ``rho = r/hK``,

        tanh(pi / lam) = 2 d / (1 + d^2 - rho^2),   sinh((pi - 2 beta)/lam) = -rho sinh(pi/lam).

    Parameters
    ----------
    delta_hk : float or array_like
        ``delta / hK`` (> 0).
    r_hk : float or array_like
        ``r / hK``.

    Returns
    -------
    lam, beta : ndarray

    Raises
    ------
    ValueError
        If ``delta_hk <= 0`` or ``|r_hk| + delta_hk >= 1``: then there is no oscillation (the
        output ``c`` can never reach the switching level ``r -+ delta``; the loop settles on one
        relay output).

    References
    ----------
    Ito 1965, Eqs. 159-161 and Fig. 29.

    Examples
    --------
    >>> import math
    >>> lam, beta = relay_first_order_frequency(0.5, 0.0)
    >>> bool(abs(lam - math.pi / (2 * math.atanh(0.5))) < 1e-14), float(beta) == math.pi / 2
    (True, True)
    """
    d = np.asarray(delta_hk, dtype=float)
    rho = np.asarray(r_hk, dtype=float)
    d, rho = np.broadcast_arrays(d, rho)
    if not np.all(np.isfinite(d)) or not np.all(np.isfinite(rho)):
        raise ValueError("delta_hk and r_hk must be finite")
    if np.any(d <= 0):
        raise ValueError("delta_hk must be > 0 (without hysteresis the relay chatters)")
    if np.any(np.abs(rho) + d >= 1):
        raise ValueError(
            "no oscillation: |r/hK| + delta/hK must be < 1 (otherwise the output never reaches "
            "the switching level and the loop settles)"
        )
    # u = artanh(2d / (1 + d^2 - rho^2)) = (1/2) ln[((1+d)^2 - rho^2) / ((1-d)^2 - rho^2)]
    u = 0.5 * (np.log1p(d - rho) + np.log1p(d + rho) - np.log1p(-d - rho) - np.log1p(-d + rho))
    lam = _PI / u
    # v = -asinh(rho sinh u), computed without overflow
    zero = rho == 0
    arho = np.where(zero, 1.0, np.abs(rho))
    log_y = np.log(arho) + u + np.log1p(-np.exp(-2 * u)) - math.log(2.0)
    big = log_y > 20
    v_small = -np.arcsinh(rho * np.sinh(np.where(big, 0.0, u)))
    v_big = -np.sign(rho) * (log_y + math.log(2.0))
    v = np.where(zero, 0.0, np.where(big, v_big, v_small))
    beta = 0.5 * (_PI - lam * v)
    return lam, beta


# --------------------------------------------------------------------------------------------
# general parametric relations (cases 2-4)
def two_switching_relations(
    plant: Plant,
    lam: float | np.ndarray,
    beta: float | np.ndarray,
    *,
    T: float = 1.0,
    mode: str = "normal",
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """The relay constants for which a two-switching oscillation ``(lambda, beta)`` exists.

    For a relay with output levels ``+-h`` (``mode="normal"``) or ``0, +h`` (``"limping"``),
    switching on at ``d + D`` and off at ``d - D``, the two switching conditions are linear in
    D and r: given ``lambda`` and ``beta`` they fix

    * normal: ``D/h = -(4/pi) sin^2(beta) Im A`` (Eq. 176, re-derived: the minus sign is
      lost in the OCR) and ``r/h = (2/pi) sin(2 beta) Re A + G(0) (2 beta/pi - 1)`` (Eq. 177);
    * limping (the relay of Ito p. 50, an on-off of height h/2 with an extra h/2 at its
      output): ``D/h = -(2/pi) sin^2(beta) Im A`` and
      ``(r - d)/h = (1/pi) sin(2 beta) Re A + G(0) beta / pi``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        The plant, gain included (``h K`` normalisation: pass the plant with K = 1).
    lam, beta : float or array_like
        Oscillation frequency ``omega T`` and half-width of the +h interval, in (0, pi).
    T : float
        Frequency normalisation, ``omega = lam / T``.
    mode : {"normal", "limping"}
    method : {"auto", "closed", "expm"}
        How the modified frequency response is evaluated.

    Returns
    -------
    hysteresis_h, offset_h : ndarray
        ``D/h`` and ``r/h`` (normal) or ``(r - d)/h`` (limping).

    Raises
    ------
    ValueError
        For a plant with an integrator (its d.c. output is not fixed by the oscillation), bad
        angles or an unknown mode or method.

    References
    ----------
    Ito 1965, Eqs. 113-116, 176-177 and p. 50 (limping mode).

    Examples
    --------
    For K/(1+sT) this is the closed form of :func:`relay_first_order`:

    >>> import control, math
    >>> D, r = two_switching_relations(control.tf([1.0], [1.0, 1.0]), 0.9, 1.2)
    >>> d2, r2, _ = relay_first_order(0.9, 1.2)
    >>> bool(abs(D - d2) < 1e-13 and abs(r - r2) < 1e-13)
    True
    """
    if mode not in ("normal", "limping"):
        raise ValueError(f"mode must be 'normal' or 'limping', got {mode!r}")
    ss = as_state_space(plant)
    g0 = ss.dc_gain()
    if not math.isfinite(g0):
        raise ValueError("the plant has an integrator: its d.c. output is free, r is not fixed")
    A = modified_frequency_response(plant, lam, beta, T=T, method=method)
    b = np.broadcast_to(_angles("beta", beta, 0.0, _PI), A.shape)
    if mode == "normal":
        D = -(4 / _PI) * np.sin(b) ** 2 * A.imag
        r = (2 / _PI) * np.sin(2 * b) * A.real + g0 * (2 * b / _PI - 1)
        return D, r
    D = -(2 / _PI) * np.sin(b) ** 2 * A.imag
    off = (1 / _PI) * np.sin(2 * b) * A.real + g0 * b / _PI
    return D, off


def first_root(f, lo: float, hi: float, num: int = 400) -> float | None:
    grid = np.geomspace(lo, hi, num)
    return first_root_on_grid(f, grid, f(grid))


def first_root_on_grid(f, grid: np.ndarray, vals: np.ndarray) -> float | None:
    """The lowest sign change of ``f`` on ``grid`` (``vals = f(grid)``, computed by the caller,
    e.g. for many functions in one batch), refined by Brent to machine precision; None if
    there is none."""
    s = np.sign(vals)
    idx = np.nonzero((s[:-1] * s[1:] < 0) & np.isfinite(vals[:-1]) & np.isfinite(vals[1:]))[0]
    if idx.size == 0:
        return None
    i = int(idx[0])

    def g(x: float) -> float:
        return float(f(np.array([x]))[0])

    return float(brentq(g, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15))


def _batched_first_roots(
    ker: LocusKernels, grid: np.ndarray, scans: np.ndarray, b1: np.ndarray, b2: np.ndarray
) -> np.ndarray:
    """For each row of ``scans`` (``Im A`` of the pair ``b1[i], b2[i]`` on ``grid``), the root
    of ``Im A`` in its lowest sign-changing grid interval, refined for all rows at once; NaN
    where a row has no sign change or the refinement did not converge (the caller then falls
    back to the one-pair search, which reports the missing root)."""
    s = np.sign(scans)
    ok = (s[:, :-1] * s[:, 1:] < 0) & np.isfinite(scans[:, :-1]) & np.isfinite(scans[:, 1:])
    has = ok.any(axis=1)
    out = np.full(scans.shape[0], np.nan)
    if not np.any(has):
        return out
    rows = np.nonzero(has)[0]
    i = np.argmax(ok[rows], axis=1)

    def f(lv: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        return four_switching_locus(ker, lv, x1, x2).imag

    res = find_root(
        f, (grid[i], grid[i + 1]), args=(b1[rows], b2[rows]),
        tolerances={"xatol": 1e-15, "xrtol": 4 * np.finfo(float).eps},
    )  # fmt: skip
    out[rows] = np.where(res.success, res.x, np.nan)
    return out


def dead_zone_relations(
    plant: Plant,
    beta1: float | np.ndarray,
    beta2: float | np.ndarray,
    *,
    T: float = 1.0,
    lam_range: tuple[float, float] = (1e-2, 1e2),
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ito's four-switching solution for the on-off with dead zone: lambda, delta/h, r/h.

    Given the pulse half-widths ``beta1`` (+h) and ``beta2`` (-h), Ito's conditions (pulses
    exactly pi apart) are ``Im A = 0`` (the lowest root in ``lam_range`` is taken), then
    ``delta/h = -(1/pi)(cos b1 + cos b2)(sin b1 + sin b2) Re A`` (App. I 2b) and
    ``r/h = r_i/h + G(0)(beta1 - beta2)/pi`` with
    ``r_i/h = (1/pi)[Sigma_R(2 b1)/2 - Sigma_R(2 b2)/2 - Sigma_R(pi - b1 + b2)]`` (Eqs. 182-183,
    re-derived; the OCR prints the sign of the second term of 183 as minus).

    The assumption that the two pulses are pi apart is exact only at r = 0 (Ito's footnote to
    Eqs. 123-124); :func:`nlservo.oscillation` solves the exact conditions.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Plant with finite d.c. gain, gain included.
    beta1, beta2 : float or array_like
        Pulse half-widths, ``beta1, beta2 > 0``, ``beta1 + beta2 < pi``.
    T : float
        Frequency normalisation.
    lam_range : (float, float)
        Search interval for the root of ``Im A`` (log grid of 400 points, then Brent; with
        Ito's closed forms, Chandrupatla's method for all angle pairs at once).
    method : {"auto", "closed", "expm"}

    Returns
    -------
    lam, delta_h, r_h : ndarray

    Raises
    ------
    ValueError
        If ``Im A`` has no root in ``lam_range`` for some angles (no oscillation of this shape),
        or on bad input.

    References
    ----------
    Ito 1965, Eqs. 120-142, 178-183 and Appendix I(2).

    Examples
    --------
    >>> import control
    >>> lam, d, r = dead_zone_relations(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]), 1.2, 1.2)
    >>> round(float(lam), 6), round(float(d), 6), bool(abs(r) < 1e-12)   # symmetric: r = 0
    (1.614837, 0.240748, True)
    """
    b1 = np.asarray(_angles("beta1", beta1, 0.0, _PI), float)
    b2 = np.asarray(_angles("beta2", beta2, 0.0, _PI), float)
    b1, b2 = np.broadcast_arrays(b1, b2)
    if np.any(b1 + b2 >= _PI):
        raise ValueError("beta1 + beta2 must be < pi (dead time between the pulses)")
    lo, hi = (float(v) for v in lam_range)
    if not (0 < lo < hi):
        raise ValueError("lam_range must be (lo, hi) with 0 < lo < hi")
    ss = as_state_space(plant)
    g0 = ss.dc_gain()
    if not math.isfinite(g0):
        raise ValueError("the plant has an integrator: its d.c. output is free, r is not fixed")
    ker = LocusKernels(plant, T, method)
    lam_out = np.empty(b1.shape)
    # With Ito's closed forms (elementwise, so the same values as one pair at a time, bit for
    # bit) Im A on the scan grid is evaluated for many pairs of angles in one batch (blocks of
    # _SCAN_BLOCK pairs). The matrix-exponential kernels gain nothing from it: one at a time.
    grid = np.geomspace(lo, hi, 400)
    pairs = list(np.ndindex(b1.shape))
    g1 = np.array([float(b1[idx]) for idx in pairs])
    g2 = np.array([float(b2[idx]) for idx in pairs])
    scans = np.empty((len(pairs), grid.size))
    block = _SCAN_BLOCK if ker.method == "closed" else 1
    for k in range(0, len(pairs), block):
        blk = slice(k, k + block)
        lam_g = np.broadcast_to(grid, (g1[blk].size, grid.size))
        scans[blk] = four_switching_locus(
            ker, lam_g, np.broadcast_to(g1[blk, None], lam_g.shape),
            np.broadcast_to(g2[blk, None], lam_g.shape),
        ).imag  # fmt: skip
    # The closed forms also refine every bracket at once (Chandrupatla's method, elementwise,
    # to the tolerances of the one-pair Brent search: 1e-15 absolute, 4 eps relative)
    batched = _batched_first_roots(ker, grid, scans, g1, g2) if ker.method == "closed" else None
    for row, idx in enumerate(pairs):
        x1, x2 = float(b1[idx]), float(b2[idx])

        def f(lv: np.ndarray, x1: float = x1, x2: float = x2) -> np.ndarray:
            return four_switching_locus(ker, lv, np.full_like(lv, x1), np.full_like(lv, x2)).imag

        if batched is not None and not math.isnan(batched[row]):
            root = float(batched[row])
        else:
            root = first_root_on_grid(f, grid, scans[row])
        if root is None:
            raise ValueError(
                f"no root of Im A in lam_range = {lam_range} for beta1 = {x1:.6g}, "
                f"beta2 = {x2:.6g}: no four-switching oscillation of this shape"
            )
        lam_out[idx] = root
    A = four_switching_locus(ker, lam_out, b1, b2)
    delta = -(1 / _PI) * (np.cos(b1) + np.cos(b2)) * (np.sin(b1) + np.sin(b2)) * A.real
    (SR1, _, _), (SR2, _, _), (SR4, _, _) = ker.many(lam_out, 2 * b1, 2 * b2, _PI - b1 + b2)
    ri = (0.5 * SR1 - 0.5 * SR2 - SR4) / _PI
    r = ri + g0 * (b1 - b2) / _PI
    return lam_out, delta, r


def saturation_relations(
    plant: Plant,
    beta: float | np.ndarray,
    *,
    slope: float = 1.0,
    T: float = 1.0,
    lam_range: tuple[float, float] = (1e-2, 1e2),
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Ito's saturation case: the frequency and the loop gain for a clipping angle (Eq. 196).

    For the loop ``K G1(s)`` behind a saturation of slope k and the clipped-sinusoid output
    with saturated half-width ``beta`` (Ito's ``alpha = pi/2 - beta``), ``Im A = 0`` gives
    ``lambda`` (lowest root in ``lam_range``) and ``Re A = C`` gives
    ``K = -pi / (k (2 alpha + sin 2 alpha) Re A_1)``, ``A_1`` computed with ``G1``.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        ``G1``, the plant with unit gain factor.
    beta : float or array_like
        Saturated half-width, in (0, pi/2).
    slope : float
        Slope k of the saturation (> 0).
    T : float
        Frequency normalisation.
    lam_range : (float, float)
        Search interval for the root of ``Im A``.
    method : {"auto", "expm", "series"}

    Returns
    -------
    lam, K : ndarray

    Raises
    ------
    ValueError
        If ``Im A`` has no root in ``lam_range`` or ``Re A >= 0`` there (no oscillation), or
        on bad input.

    References
    ----------
    Ito 1965, Eqs. 186-196 (Section 3.5).

    Examples
    --------
    Light clipping tends to the describing-function answer ``lambda = sqrt(3)``, ``K = 2``:

    >>> import control
    >>> lam, K = saturation_relations(control.tf([-1.0, 1.0], [1.0, 2.0, 1.0]), 0.01)
    >>> bool(abs(lam - 3 ** 0.5) < 1e-3), bool(abs(K - 2) < 1e-2)
    (True, True)
    """
    b = np.asarray(_angles("beta", beta, 0.0, 0.5 * _PI), float)
    slope = positive("slope", slope)
    lo, hi = (float(v) for v in lam_range)
    if not (0 < lo < hi):
        raise ValueError("lam_range must be (lo, hi) with 0 < lo < hi")
    lam_out = np.empty(b.shape)
    K_out = np.empty(b.shape)
    for idx in np.ndindex(b.shape):
        bv = float(b[idx])

        def f(lv: np.ndarray, bv: float = bv) -> np.ndarray:
            return modified_frequency_response(
                plant, lv, bv, T=T, waveform="saturation", method=method
            ).imag

        root = first_root(f, lo, hi)
        if root is None:
            raise ValueError(f"no root of Im A in lam_range = {lam_range} for beta = {bv:.6g}")
        A = modified_frequency_response(plant, root, bv, T=T, waveform="saturation", method=method)
        if A.real >= 0:
            raise ValueError(f"Re A >= 0 at the root for beta = {bv:.6g}: no oscillation")
        al = 0.5 * _PI - bv
        lam_out[idx] = root
        K_out[idx] = -_PI / (slope * (2 * al + math.sin(2 * al)) * float(A.real))
    return lam_out, K_out
