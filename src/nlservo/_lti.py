"""Linear time-invariant building blocks: plant validation and exact affine propagation.

Between two switchings every loop in this library is a linear system with a constant input,

    x' = M x + b,

whose solution is closed-form: x(tau) = Phi(tau) x0 + Gamma(tau) b with the block matrix
exponential ``expm([[M, b], [0, 0]] tau) = [[Phi, Gamma b], [0, 1]]``. Evaluating that
exponential (batched over many tau at once) is the only "integration" the engine does.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from ._types import Plant

__all__ = ["StateSpaceData", "as_state_space", "AffineFlow", "expm_batch"]


def expm_batch(X: np.ndarray) -> np.ndarray:
    """Matrix exponentials of a stack of small matrices, shape (N, m, m).

    Scaling and squaring with a degree-18 Taylor polynomial (Horner form) after scaling to a
    1-norm of at most 1/2, where the truncation error is below 1e-22; vectorised over the
    stack, so a dense output grid costs a few batched products instead of one
    ``scipy.linalg.expm`` call per point. Checked against ``scipy.linalg.expm`` in the tests.

    The scaling is common to the stack (from its largest 1-norm). A single matrix (2-d input
    or a stack of one) is multiplied with ``np.dot`` on 2-d arrays, which calls the same BLAS
    product as ``np.matmul`` on the stack (the same result, bit for bit) at a third of its
    call overhead; the Horner steps work in place. The first step, ``I + (Y @ I) / 18``, is
    ``I + Y / 18`` exactly.
    """
    X = np.asarray(X, dtype=float)
    single = X.ndim == 2
    if single:
        X = X[None]
    if X.shape[0] == 0:
        return np.zeros_like(X)
    norm = float(np.max(np.abs(X).sum(axis=-2)))
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    Y = X / (2.0**s)
    if X.shape[0] == 1:
        E = _taylor_squared(Y[0], s, np.dot)
        return E if single else E[None]
    return _taylor_squared(Y, s, np.matmul)


def _taylor_squared(Y: np.ndarray, s: int, product) -> np.ndarray:
    """``T18(Y)^(2^s)``: the Horner steps of :func:`expm_batch`, in place."""
    eye = np.eye(Y.shape[-1])
    E = np.divide(Y, 18.0, out=np.empty(Y.shape))
    E += eye
    T = np.empty(Y.shape)
    for k in range(17, 0, -1):
        product(Y, E, out=T)
        T /= k
        T += eye
        E, T = T, E
    for _ in range(s):
        product(E, E, out=T)
        E, T = T, E
    return E


@dataclass(frozen=True)
class StateSpaceData:
    """Real SISO continuous-time state-space matrices ``x' = A x + B u, y = C x + D u``."""

    A: np.ndarray
    B: np.ndarray  # shape (n,)
    C: np.ndarray  # shape (n,)
    D: float

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def dc_gain(self) -> float:
        """Steady-state gain, ``inf`` for a plant with an integrator."""
        try:
            return float(self.D - self.C @ np.linalg.solve(self.A, self.B))
        except np.linalg.LinAlgError:
            return float("inf")


# Conversions are cached per plant object (python-control LTI objects are not mutated in
# place by this library); the weak reference makes a recycled id() a miss.
_SS_CACHE: dict[tuple[int, bool], tuple[weakref.ref, StateSpaceData]] = {}


def as_state_space(plant: Plant, *, strictly_proper: bool = True) -> StateSpaceData:
    """Validate a python-control plant and return its state-space matrices.

    Parameters
    ----------
    plant : control.TransferFunction or control.StateSpace
        Continuous-time SISO linear plant.
    strictly_proper : bool
        If True (the default) the plant must have no direct feedthrough (D = 0); with a
        feedthrough a switching element in a feedback loop forms an algebraic loop.

    Returns
    -------
    StateSpaceData

    Raises
    ------
    ValueError
        If the plant is not a python-control LTI object, not SISO, discrete-time, improper, or
        (with ``strictly_proper``) has a feedthrough term.

    Examples
    --------
    >>> import control
    >>> ss = as_state_space(control.tf([1], [1, 1.6, 0]))
    >>> ss.order
    2
    """
    key = (id(plant), strictly_proper)
    hit = _SS_CACHE.get(key)
    if hit is not None and hit[0]() is plant:
        return hit[1]
    out = _as_state_space(plant, strictly_proper)
    try:
        ref = weakref.ref(plant)
    except TypeError:  # pragma: no cover - LTI objects support weak references
        return out
    if len(_SS_CACHE) > 256:
        _SS_CACHE.clear()
    _SS_CACHE[key] = (ref, out)
    return out


def _as_state_space(plant: Plant, strictly_proper: bool) -> StateSpaceData:
    if isinstance(plant, control.TransferFunction):
        if plant.ninputs != 1 or plant.noutputs != 1:
            raise ValueError("plant must be SISO (one input, one output)")
        num = np.atleast_1d(np.squeeze(plant.num[0][0]))
        den = np.atleast_1d(np.squeeze(plant.den[0][0]))
        num = num[np.argmax(num != 0) :] if np.any(num) else np.zeros(1)
        den = den[np.argmax(den != 0) :]
        if len(num) > len(den):
            raise ValueError(
                "plant must be proper (numerator degree <= denominator degree); "
                f"got degrees {len(num) - 1} > {len(den) - 1}"
            )
        sys = control.ss(plant)
    elif isinstance(plant, control.StateSpace):
        sys = plant
    else:
        raise ValueError(
            "plant must be a control.TransferFunction or control.StateSpace, "
            f"got {type(plant).__name__}"
        )
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError("plant must be SISO (one input, one output)")
    if sys.dt not in (0, None):
        raise ValueError(f"plant must be continuous-time (dt = 0), got dt = {sys.dt}")
    A = np.asarray(sys.A, dtype=float)
    B = np.asarray(sys.B, dtype=float).reshape(-1)
    C = np.asarray(sys.C, dtype=float).reshape(-1)
    D = float(np.asarray(sys.D, dtype=float).reshape(-1)[0]) if A.size or sys.D.size else 0.0
    if A.shape[0] == 0:
        raise ValueError("plant must have at least one state (a pure gain has no dynamics)")
    if strictly_proper and D != 0.0:
        raise ValueError(f"plant must be strictly proper (D = 0) for a switching loop; got D = {D}")
    return StateSpaceData(A=A, B=B, C=C, D=D)


class AffineFlow:
    """Exact flow of ``x' = M x + b``: ``x(tau) = Phi(tau) x0 + Gamma(tau) b``.

    The flow is evaluated by its Taylor series about anchor points ``k H`` spaced so that
    ``||M|| H <= 1``; 24 terms then truncate below 1e-25 of the leading term, so the result is
    exact to rounding for any ``M`` (defective ones included: a critically damped loop has a
    double pole). The anchors are reached by the exact one-step transition ``Phi(H)``, and
    everything is vectorised over the requested offsets ``tau``. The augmented matrix
    exponential (``transition``) gives the same values and is used by the tests as a check.

    Parameters
    ----------
    M : (n, n) array_like
    b : (n,) array_like

    Examples
    --------
    The double integrator with unit input from rest: x1 = tau**2 / 2, x2 = tau.

    >>> flow = AffineFlow([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0])
    >>> flow.states([0.0, 0.0], [2.0]).round(12).tolist()
    [[2.0, 2.0]]
    """

    _TERMS = 24
    _H_MAX = 2.0**40  # largest anchor spacing: delta^_TERMS stays finite (2^960) for delta < H
    # Anchors stored per start state at most; beyond, an anchor is reached by binary powers
    # of the one-step transition (log2(k) products), so work and memory stay bounded.
    _MAX_ANCHORS = 64

    def __init__(self, M: np.ndarray, b: np.ndarray) -> None:
        M = np.asarray(M, dtype=float)
        b = np.asarray(b, dtype=float).reshape(-1)
        n = M.shape[0]
        if M.shape != (n, n) or b.shape != (n,):
            raise ValueError("M must be square (n, n) and b of length n")
        self.M = M
        self.b = b
        self.n = n
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = M
        aug[:n, n] = b
        self._aug = aug
        self.eigenvalues = np.linalg.eigvals(M) if n else np.zeros(0)
        self.spectral_radius = float(np.max(np.abs(self.eigenvalues))) if n else 0.0
        # the largest real part of a mode (-inf without modes): > 0 unstable, >= 0 no decay
        self.max_real = float(np.max(self.eigenvalues.real)) if n else -math.inf
        norm = float(np.max(np.abs(M).sum(axis=0))) if n else 0.0
        # A badly scaled realisation (python-control's companion form of a plant with poles
        # spread over decades has entries up to |p|^n) makes ||M|| >> the spectral radius and
        # the Taylor step 1/||M|| tiny. A diagonal similarity by powers of two (exact in
        # floating point) balances M; the flow is computed in the balanced coordinates
        # x = D z, and only where that shrinks the norm substantially.
        self._scale: np.ndarray | None = None
        if n > 1 and norm > 0:
            Mb, (sc, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
            norm_b = float(np.max(np.abs(Mb).sum(axis=0)))
            if norm_b < 0.25 * norm:
                self._scale = sc
                M, b, norm = Mb, b / sc, norm_b
        self._Mi, self._bi = M, b  # the matrices the series is built on
        # The anchor spacing: ||M|| H <= 1 bounds the series' terms by H / j!. A (near-)
        # nilpotent M (Hopkins' servo with zeta -> 0, saturated: balancing shrinks its norm
        # without bound) or M = 0 would make H huge or infinite, and the powers delta^j of the
        # series overflow (delta^24 past 1.8e308 for delta > 2^42.6): the one-step transition
        # and any state that far out read inf * 0 = NaN, though every term delta^j M^(j-1) / j!
        # is finite. A shorter spacing keeps ||M|| H <= 1, so the cap H <= _H_MAX (H^24 <=
        # 2^960) costs no accuracy, and it changes no flow with ||M|| >= 2^-40.
        self.H = min(1.0 / norm, self._H_MAX) if norm > 0 else self._H_MAX
        K = self._TERMS
        powers = np.empty((K, n, n))
        powers[0] = np.eye(n)
        for j in range(1, K):
            powers[j] = powers[j - 1] @ M
        self._inv_fact = 1.0 / np.cumprod(np.arange(1, K + 1, dtype=float))  # 1/j!, j=1..K
        # rows M^(j-1) / j!, flattened: S(delta) = sum_j delta^j M^(j-1) / j! is one product
        self._scaled_powers = (self._inv_fact[:, None, None] * powers).reshape(K, n * n)
        self._anchor_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._window_cache: dict[bytes, object] = {}
        self._output_cache: dict[tuple[bytes, bytes, int], tuple] = {}
        c = self.H ** np.arange(1, K + 1) * self._inv_fact
        # x(H) = x + sum_j c_j M^(j-1) (M x + b) = Phi_H x + g_H
        S = np.tensordot(c, powers, axes=1)  # sum_j c_j M^(j-1)
        self._phi_H = np.eye(n) + S @ M
        self._g_H = S @ b
        step = np.eye(n + 1)
        step[:n, :n], step[:n, n] = self._phi_H, self._g_H
        self._step_powers = [step]  # step^(2^j), grown on demand
        self._hex_powers: list[list[np.ndarray]] = []  # step^(d 16^i), d = 1..15
        self._far_cache: dict[tuple[bytes, int], np.ndarray] = {}

    def transition(self, tau: np.ndarray) -> np.ndarray:
        """Batched augmented exponentials, shape (len(tau), n+1, n+1)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        return expm_batch(tau[:, None, None] * self._aug[None, :, :])

    def _far_anchors(self, x0: np.ndarray, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States at k H for the given k (any size) and their derivatives, by binary powers
        of the one-step transition: ``log2(k)`` products each, no table of all anchors."""
        n = self.n
        z = np.empty((ks.size, n + 1))
        z[:, :n], z[:, n] = x0, 1.0
        nbits = int(ks.max()).bit_length() if ks.size else 0
        while len(self._step_powers) < nbits:
            P = self._step_powers[-1]
            self._step_powers.append(P @ P)
        if ks.size <= 4:  # a few anchors (a switching state, a root): base-16 digits of k
            key0 = x0.tobytes()
            for i, k in enumerate(ks.tolist()):
                hit = self._far_cache.get((key0, k))
                if hit is not None:
                    z[i, :n] = hit
                    continue
                zi, digit = z[i], 0
                while k:
                    k, d = divmod(k, 16)
                    if d:
                        zi = self._hex_power(digit, d) @ zi
                    digit += 1
                z[i] = zi
                if len(self._far_cache) > 64:
                    self._far_cache.clear()
                self._far_cache[(key0, int(ks[i]))] = zi[:n].copy()
        else:
            for j in range(nbits):
                sel = ((ks >> j) & 1).astype(bool)
                if np.any(sel):
                    z[sel] = z[sel] @ self._step_powers[j].T
        xs = z[:, :n]
        return xs, xs @ self._Mi.T + self._bi

    def _hex_power(self, digit: int, d: int) -> np.ndarray:
        """``step^(d 16^digit)``, d = 1..15, tabulated on first use."""
        while len(self._hex_powers) <= digit:
            j = 4 * len(self._hex_powers)
            while len(self._step_powers) <= j:
                P = self._step_powers[-1]
                self._step_powers.append(P @ P)
            base = self._step_powers[j]
            row = [base]
            for _ in range(14):
                row.append(row[-1] @ base)
            self._hex_powers.append(row)
        return self._hex_powers[digit][d - 1]

    def _anchors(self, x0: np.ndarray, kmax: int) -> tuple[np.ndarray, np.ndarray]:
        """States at k H, k = 0..kmax, and their derivatives M x + b."""
        if kmax > self._MAX_ANCHORS:
            raise ValueError("kmax beyond _MAX_ANCHORS: use _far_anchors")  # pragma: no cover
        key = x0.tobytes()
        cached = self._anchor_cache.get(key)
        if cached is not None and cached[0].shape[0] > kmax:
            return cached
        xs = np.empty((kmax + 1, self.n))
        xs[0] = x0
        for k in range(kmax):
            xs[k + 1] = self._phi_H @ xs[k] + self._g_H
        f = xs @ self._Mi.T + self._bi
        if len(self._anchor_cache) > 256:
            self._anchor_cache.clear()
        self._anchor_cache[key] = (xs, f)
        return xs, f

    def states(self, x0: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """States at the offsets ``tau`` (>= 0) from ``x0``, shape (len(tau), n)."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        x0 = np.ascontiguousarray(x0, dtype=float)
        if tau.size and np.min(tau) < 0:
            raise ValueError("tau must be >= 0")
        if self._scale is not None:
            return self._states(x0 / self._scale, tau) * self._scale
        return self._states(x0, tau)

    def _states(self, x0: np.ndarray, tau: np.ndarray) -> np.ndarray:
        k = np.floor(tau / self.H).astype(np.int64)
        kmax = int(k.max()) if tau.size else 0
        if kmax > self._MAX_ANCHORS:
            if k.size == 1:
                ku, inv = k, np.zeros(1, dtype=np.int64)
            else:
                ku, inv = np.unique(k, return_inverse=True)
            xs, f = self._far_anchors(x0, ku)
            xs, f, k = xs[inv], f[inv], np.arange(k.size)
            delta = tau - ku[inv] * self.H
        else:
            xs, f = self._anchors(x0, kmax)
            delta = tau - k * self.H
        n, K = self.n, self._TERMS
        # x(kH + delta) = x_k + S(delta) f_k with S(delta) = sum_j delta^j M^(j-1) / j!
        if tau.size == 1:  # the root finder's case: no batching overhead
            S1 = (np.cumprod(np.full(K, delta[0])) @ self._scaled_powers).reshape(n, n)
            return (xs[k[0]] + S1 @ f[k[0]])[None, :]
        if tau.size <= 64:
            P = np.cumprod(np.broadcast_to(delta[:, None], (tau.size, K)), axis=1)
        else:  # long grids: K vector products beat a strided accumulate
            P = np.empty((K, tau.size))
            P[0] = delta
            for j in range(1, K):
                np.multiply(P[j - 1], delta, out=P[j])
            P = P.T
        S = (P @ self._scaled_powers).reshape(tau.size, n, n)
        return xs[k] + np.matmul(S, f[k][:, :, None])[:, :, 0]

    def search_states(self, x0: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """States for a crossing search: :meth:`states`, or, where those would need more
        than ``_MAX_ANCHORS`` anchors (a stiff or badly scaled flow far from ``x0``), the
        modal solution ``x_eq + V exp(Lambda tau) V^-1 (x0 - x_eq)`` when ``M`` is invertible
        with well-conditioned eigenvectors: a few exponentials per point instead of
        ``log2(tau ||M||)`` matrix products. Accurate to about ``cond(V) * eps`` relative,
        enough to bracket a crossing; the crossing itself is refined on :meth:`output_at`."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))
        if tau.size == 0 or float(np.max(tau)) <= self._MAX_ANCHORS * self.H:
            return self._window_states(x0, tau)
        modal = self._modal()
        if modal is None:
            return self.states(x0, tau)
        lam, V, Vinv, x_eq = modal
        w = Vinv @ (np.asarray(x0, dtype=float) - x_eq)
        with np.errstate(over="ignore", invalid="ignore"):
            z = np.exp(np.outer(tau, lam)) * w
        return (z @ V.T).real + x_eq

    def _window_states(self, x0: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """:meth:`states` on a search window that recurs (the first window of every segment
        of a branch is the same grid): from the second request on, by the transitions
        ``x(tau_j) = Phi(tau_j) x0 + gamma(tau_j)`` tabulated from the same series (the series
        is affine in ``x0``: gamma from 0, the columns of Phi from the unit vectors), one
        product instead of the anchors and the series."""
        if tau.size < 2:
            return self.states(x0, tau)
        key = tau.tobytes()
        cache = self._window_cache
        hit = cache.get(key)
        if hit is None:
            cache[key] = False  # seen once: tabulate on the next request
            return self.states(x0, tau)
        if hit is False:
            n = self.n
            gam = self.states(np.zeros(n), tau)
            phi = np.stack([self.states(np.eye(n)[j], tau) - gam for j in range(n)], axis=2)
            if len(cache) > 16:
                cache.clear()
            hit = cache[key] = (phi, gam)
        phi, gam = hit
        return phi @ np.asarray(x0, dtype=float) + gam

    def _modal(self):
        if not hasattr(self, "_modal_cache"):
            out = None
            try:
                # in the balanced coordinates when M is balanced: a companion form's
                # eigenvectors (a Vandermonde matrix) are hopelessly ill-conditioned, the
                # balanced ones are not; the scaling is by powers of two, so exact
                lam, V = np.linalg.eig(self._Mi)
                if np.linalg.cond(V) < 1e6 and np.min(np.abs(lam)) > 1e-12 * self.spectral_radius:
                    z_eq = -np.linalg.solve(self._Mi, self._bi)
                    Vinv = np.linalg.inv(V)
                    if self._scale is not None:
                        sc = self._scale
                        V, Vinv, z_eq = sc[:, None] * V, Vinv / sc[None, :], sc * z_eq
                    out = (lam, V, Vinv, z_eq)
            except np.linalg.LinAlgError:
                out = None
            self._modal_cache = out
        return self._modal_cache

    # Largest grid the modal crossing search keeps per flow (points; 16 bytes per point and mode).
    _MODAL_GRID_MAX = 20_000

    def modal_grid(self) -> tuple[np.ndarray, np.ndarray, float] | None:
        """The crossing-search grid of the modal solution, shared by every segment of this flow.

        Offsets ``tau_j`` from 0 to ``T = 50 / min|Re(lambda)|``, spaced ``0.5 / rho(tau)`` where
        ``rho(tau)`` is the largest ``|lambda|`` of the modes still alive there
        (``Re(lambda) tau > -50``), with the exponentials ``exp(lambda_i tau_j)``: a segment of
        this branch from any state is ``e(tau) = e_inf + Re(E @ beta)``, one product. Returns
        ``(taus, E, T)``, or None when the flow has no well-conditioned modal form, is not
        asymptotically stable, or the grid would exceed ``_MODAL_GRID_MAX`` points (a slowly
        decaying oscillation).
        """
        if not hasattr(self, "_modal_grid_cache"):
            self._modal_grid_cache = self._build_modal_grid()
        return self._modal_grid_cache

    def _build_modal_grid(self):
        modal = self._modal()
        if modal is None or self.n == 0:
            return None
        lam = modal[0]
        if float(np.max(lam.real)) >= 0.0:
            return None
        dies = 50.0 / -lam.real  # the offset where each mode has decayed by e^-50
        order = np.argsort(dies)
        bps = np.concatenate([[0.0], dies[order]])
        mags = np.abs(lam)[order]
        # on [bps[i], bps[i+1]) the modes order[i:] are alive
        live_max = np.maximum.accumulate(mags[::-1])[::-1]
        steps = 0.5 / live_max
        lengths = np.diff(bps)
        counts = np.ceil(lengths / steps)
        if float(np.sum(counts)) > self._MODAL_GRID_MAX:
            return None
        parts = [
            bps[i] + steps[i] * np.arange(int(counts[i])) for i in range(lam.size) if counts[i]
        ]
        taus = np.concatenate([*parts, [bps[-1]]])
        taus = taus[np.concatenate([[True], np.diff(taus) > 0])]
        with np.errstate(under="ignore"):
            E = np.exp(np.outer(taus, lam))
        return taus, E, float(bps[-1])

    def modal_output(self, x0: np.ndarray, c: np.ndarray) -> tuple[float, np.ndarray]:
        """``(y_inf, beta)`` with ``c @ x(tau) = y_inf + Re(sum_i beta_i exp(lambda_i tau))`` in
        the modal form (see :meth:`modal_grid`); requires a modal form."""
        lam, V, Vinv, x_eq = self._modal()
        w = Vinv @ (np.asarray(x0, dtype=float) - x_eq)
        return float(c @ x_eq), (np.asarray(c) @ V) * w

    def _output_coef(self, x0: np.ndarray, c: np.ndarray, k: int) -> tuple:
        """``(c x_k, q, dq)``: the series of ``c @ x(k H + d)`` about anchor ``k`` (in the
        coordinates the series is built in), ``q_j = c M^(j-1) f_k / j!`` and ``j q_j``."""
        x0c = np.ascontiguousarray(x0, dtype=float)
        xk, fk = self._anchor(x0c, k)
        n, K = self.n, self._TERMS
        # q_j = c M^(j-1) f_k / j!, j = 1..K
        q = (self._scaled_powers.reshape(K, n, n) @ fk) @ c
        return float(xk @ c), q.tolist(), (q * np.arange(1, K + 1)).tolist()

    def output_at(self, x0: np.ndarray, c: np.ndarray, tau: float) -> tuple[float, float]:
        """``(c @ x(tau), c @ x'(tau))`` for one offset, as Python floats.

        The same Taylor series as :meth:`states`, contracted with ``c`` once per anchor and
        evaluated by Horner's rule: the root finder's inner loop, without array overhead.
        """
        tau = float(tau)
        if tau < 0:
            raise ValueError("tau must be >= 0")
        if self._scale is not None:
            x0, c = np.asarray(x0, dtype=float) / self._scale, np.asarray(c) * self._scale
        k = int(math.floor(tau / self.H))
        key = (x0.tobytes(), c.tobytes(), k)
        coef = self._output_cache.get(key)
        if coef is None:
            coef = self._output_coef(x0, c, k)
            if len(self._output_cache) > 4096:
                self._output_cache.clear()
            self._output_cache[key] = coef
        return _horner(coef, tau - k * self.H)

    def output_fn(self, x0: np.ndarray, c: np.ndarray) -> Callable[[float], tuple[float, float]]:
        """:meth:`output_at` for fixed ``x0`` and ``c``, as a function of ``tau`` alone.

        The same series and the same arithmetic, so the same values to the last bit, with the
        anchors' coefficients kept by the function itself: a root finder calls it many times
        on one segment, and each call skips building the shared cache's key from the arrays.

        Examples
        --------
        >>> flow = AffineFlow([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0])
        >>> at = flow.output_fn(np.zeros(2), np.array([1.0, 0.0]))
        >>> at(2.0) == flow.output_at(np.zeros(2), np.array([1.0, 0.0]), 2.0)
        True
        """
        x0 = np.ascontiguousarray(x0, dtype=float)
        c = np.asarray(c)
        if self._scale is not None:
            x0, c = x0 / self._scale, c * self._scale
        H, coefs = self.H, {}

        def at(tau: float) -> tuple[float, float]:
            tau = float(tau)
            if tau < 0:
                raise ValueError("tau must be >= 0")
            k = int(math.floor(tau / H))
            coef = coefs.get(k)
            if coef is None:
                coef = coefs[k] = self._output_coef(x0, c, k)
            return _horner(coef, tau - k * H)

        return at

    def state(self, x0: np.ndarray, tau: float) -> np.ndarray:
        """State at one offset ``tau``.

        :meth:`states` for one offset, by the same arithmetic (so the same bits) without
        the batching: the anchor, the offset ``d`` from it and one vector of powers of ``d``.
        """
        if np.ndim(tau) != 0:
            return self.states(x0, np.array([tau]))[0]
        tau = float(tau)
        q = tau / self.H
        if not 0.0 <= q < 2.0**62:  # negative, NaN, or beyond an int64 anchor index
            return self.states(x0, np.array([tau]))[0]
        x0 = np.ascontiguousarray(x0, dtype=float)
        if self._scale is not None:
            return self._state1(x0 / self._scale, tau, math.floor(q)) * self._scale
        return self._state1(x0, tau, math.floor(q))

    def _anchor(self, x0: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The state and rate ``(x_k, f_k)`` at anchor ``k`` (far anchors by binary powers)."""
        if k > self._MAX_ANCHORS:
            xs, f = self._far_anchors(x0, np.array([k], dtype=np.int64))
            return xs[0], f[0]
        xs, f = self._anchors(x0, k)
        return xs[k], f[k]

    def _state1(self, x0: np.ndarray, tau: float, k: int) -> np.ndarray:
        """The size-one case of :meth:`_states`: anchor ``k = floor(tau / H)``."""
        xk, fk = self._anchor(x0, k)
        delta = tau - k * self.H
        n = self.n
        S1 = (np.cumprod(np.full(self._TERMS, delta)) @ self._scaled_powers).reshape(n, n)
        return xk + S1 @ fk

    def derivative(self, x: np.ndarray) -> np.ndarray:
        """``M x + b`` for one state or a stack of states (last axis = state)."""
        return x @ self.M.T + self.b

    def equilibrium(self) -> np.ndarray | None:
        """The equilibrium ``-M^{-1} b`` if M is invertible, else None (solved once per flow;
        each call returns its own copy)."""
        if not hasattr(self, "_equilibrium_cache"):
            try:
                self._equilibrium_cache = -np.linalg.solve(self.M, self.b)
            except np.linalg.LinAlgError:
                self._equilibrium_cache = None
        xe = self._equilibrium_cache
        return None if xe is None else xe.copy()


def _horner(coef: tuple, d: float) -> tuple[float, float]:
    """``(y0 + sum_j q_j d^j, sum_j j q_j d^(j-1))`` from ``coef = (y0, q, dq)``, Horner's rule."""
    y0, q, dq = coef
    y = 0.0
    for qj in reversed(q):
        y = y * d + qj
    yd = 0.0
    for dj in reversed(dq):
        yd = yd * d + dj
    return y0 + y * d, yd
