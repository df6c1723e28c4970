"""Exact steady periodic response of an LTI plant to a piecewise-smooth periodic input.

The input over one period, as a function of the angle theta = omega t, is given segment by
segment as ``u = c0 + c1 theta + c2 cos(theta) + c3 sin(theta)``. Appending the states
``theta, cos theta, sin theta, 1`` and the running integral ``q`` of the output to the plant
state makes every segment a linear system ``z' = W z`` (in theta), solved by one matrix
exponential. The periodic state follows from the monodromy, ``(I - Phi_xx) x0 = g``; for a plant
with an integrator ``I - Phi_xx`` is singular and any periodic solution is taken (least squares):
it differs from the others by a constant output, removed with the mean. What is returned is the
AC part of the output, ``y - mean(y)``: exactly the Fourier sum
``sum_{n != 0} u_n G(j n omega) e^{j n theta}`` that Ito writes as an infinite series (Eq. 102).

This is the "closed form for any state-space plant" of the locus method: Tsypkin's sums,
evaluated through matrix exponentials instead of term by term.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._lti import StateSpaceData, expm_batch

__all__ = ["InputSegment", "expm_groups", "periodic_ac_response"]

_TWO_PI = 2.0 * np.pi


def expm_groups(Xs: list[np.ndarray] | np.ndarray) -> list[np.ndarray | None]:
    """``[expm_batch(X) for X in Xs]`` in one batched evaluation, bit for bit.

    Each stack ``X`` (shape (N_g, p, p), all with the same p) keeps its own scaling (from its
    largest 1-norm, as :func:`nlservo._lti.expm_batch` chooses it), the Horner products act
    matrix by matrix (a stacked product gives each matrix the result of its own product) and
    each stack is squared its own number of times. Many small exponentials then cost the
    call overhead of one. A stack on which ``expm_batch`` raises (a norm that is not finite
    or too large to scale) gives None.

    Parameters
    ----------
    Xs : list of ndarray, each of shape (N_g, p, p), or one array of shape (G, N, p, p)

    Returns
    -------
    list of ndarray or None
    """
    if isinstance(Xs, np.ndarray) and Xs.ndim == 4 and Xs.shape[1] > 0:
        # stacks of one shape (G, N, p, p): their norms at once (the same column sums, each
        # over p entries in order, and the same maxima)
        norms = np.abs(Xs).sum(axis=-2).max(axis=(1, 2)).tolist()
    else:
        norms = [None] * len(Xs)
    sizes = [int(np.shape(X)[0]) for X in Xs]
    p = int(np.shape(Xs[0])[-1])
    divs, reps, ok = [], [], []
    for X, size, norm in zip(Xs, sizes, norms, strict=True):
        if size == 0:
            divs.append(1.0)
            reps.append(0)
            ok.append(True)
            continue
        if norm is None:
            norm = float(np.max(np.abs(X).sum(axis=-2)))
        try:  # the scaling of expm_batch, and where it raises
            s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
            div = 2.0**s
        except (OverflowError, ValueError):
            s, div = 0, 1.0
            ok.append(False)
        else:
            ok.append(True)
        divs.append(div)
        reps.append(s)
    if isinstance(Xs, np.ndarray):
        X = np.asarray(Xs, dtype=float).reshape(-1, p, p)
    else:
        X = np.concatenate([np.asarray(X, dtype=float).reshape(-1, p, p) for X in Xs])
    div_rows = np.repeat(np.array(divs), sizes)
    s_rows = np.repeat(np.array(reps, dtype=int), sizes)
    Y = X / div_rows[:, None, None]
    eye = np.eye(p)
    E = Y / 18.0
    E += eye
    T = np.empty(E.shape)
    for k in range(17, 0, -1):
        np.matmul(Y, E, out=T)
        T /= k
        T += eye
        E, T = T, E
    for j in range(int(s_rows.max(initial=0))):
        sel = np.nonzero(s_rows > j)[0]
        E[sel] = E[sel] @ E[sel]
    out: list[np.ndarray | None] = []
    start = 0
    for size, good in zip(sizes, ok, strict=True):
        out.append(E[start : start + size] if good else None)
        start += size
    return out


@dataclass(frozen=True)
class InputSegment:
    """``u(theta) = c0 + c1 theta + c2 cos(theta) + c3 sin(theta)`` on ``[start, stop)``."""

    start: float
    stop: float
    c0: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    c3: float = 0.0


def _segment_matrix(ss: StateSpaceData, omega: np.ndarray, seg: InputSegment) -> np.ndarray:
    """W for each omega, shape (len(omega), n+5, n+5); state [x, theta, cos, sin, 1, q]."""
    n = ss.order
    m = n + 5
    it, ic, is_, i1, iq = n, n + 1, n + 2, n + 3, n + 4
    W = np.zeros((omega.size, m, m))
    inv = 1.0 / omega
    W[:, :n, :n] = ss.A[None] * inv[:, None, None]
    Bw = ss.B[None, :] * inv[:, None]
    W[:, :n, i1] = Bw * seg.c0
    W[:, :n, it] = Bw * seg.c1
    W[:, :n, ic] = Bw * seg.c2
    W[:, :n, is_] = Bw * seg.c3
    W[:, it, i1] = 1.0
    W[:, ic, is_] = -1.0
    W[:, is_, ic] = 1.0
    W[:, iq, :n] = ss.C[None, :]
    return W


def periodic_ac_response(
    ss: StateSpaceData,
    omega: np.ndarray,
    segments: list[InputSegment],
    theta_eval: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """AC part of the steady periodic output and its theta-derivative.

    Parameters
    ----------
    ss : StateSpaceData
        Strictly proper plant.
    omega : ndarray, shape (M,)
        Angular frequencies (> 0).
    segments : list of InputSegment
        Contiguous segments covering one period ``[segments[0].start, segments[0].start + 2 pi)``.
    theta_eval : ndarray, shape (M, E)
        Angles at which to evaluate, one row per omega, inside the period.

    Returns
    -------
    y_ac : ndarray, shape (M, E)
        ``y - mean(y)`` at the angles.
    dy : ndarray, shape (M, E)
        ``d y / d theta`` at the angles (the derivative just after the angle where the input
        jumps).
    x : ndarray, shape (M, E, n)
        The periodic plant state (for an integrator plant, one representative).

    Raises
    ------
    ValueError
        If the plant resonates at a harmonic of omega (an undamped mode at ``j k omega``), so
        that no unique periodic AC response exists.
    """
    omega = np.asarray(omega, dtype=float).reshape(-1)
    theta_eval = np.asarray(theta_eval, dtype=float)
    if theta_eval.ndim == 1:
        theta_eval = np.broadcast_to(theta_eval, (omega.size, theta_eval.size))
    M, E = theta_eval.shape
    n = ss.order
    m = n + 5
    th0 = segments[0].start
    starts = np.array([s.start for s in segments])
    stops = np.array([s.stop for s in segments])
    if abs(stops[-1] - th0 - _TWO_PI) > 1e-9 or np.any(np.abs(starts[1:] - stops[:-1]) > 1e-12):
        raise ValueError("segments must be contiguous and cover exactly one period (2 pi)")
    Ws = [_segment_matrix(ss, omega, s) for s in segments]
    th = theta_eval
    seg_idx = np.clip(np.searchsorted(starts, th, side="right") - 1, 0, len(segments) - 1)
    y = np.empty((M, E))
    dy = np.empty((M, E))
    xs = np.empty((M, E, n))
    used = [k for k in range(len(segments)) if np.any(seg_idx == k)]
    Xe = [Ws[k][np.nonzero(seg_idx == k)[0]] * (th[seg_idx == k] - segments[k].start)[:, None, None]
          for k in used]  # fmt: skip
    # the segment maps and the evaluation points' maps: one batched exponential
    Es_all = expm_groups([W * (s.stop - s.start) for W, s in zip(Ws, segments, strict=True)] + Xe)
    Es, Ee = Es_all[: len(segments)], dict(zip(used, Es_all[len(segments) :], strict=True))
    if any(Ek is None for Ek in Es):  # the error expm_batch raises
        Es = [expm_batch(W * (s.stop - s.start)) for W, s in zip(Ws, segments, strict=True)]
    # chain over the segments: augmented state at every segment start, for a unit basis
    Phi = np.broadcast_to(np.eye(m), (M, m, m)).copy()
    starts_maps = []
    for Ek in Es:
        starts_maps.append(Phi.copy())
        Phi = Ek @ Phi
    # z0 = [x0, th0, cos th0, sin th0, 1, 0]; rest part fixed
    rest = np.zeros(m)
    rest[n : n + 4] = [th0, np.cos(th0), np.sin(th0), 1.0]
    Pxx = Phi[:, :n, :n]
    g = Phi[:, :n, :] @ rest
    lhs = np.eye(n)[None] - Pxx
    x0 = np.empty((M, n))
    # the well-conditioned rows at once (stacked LAPACK calls: the same result per matrix)
    try:
        conds = np.linalg.cond(lhs)
    except np.linalg.LinAlgError:  # pragma: no cover
        conds = np.full(M, np.nan)
    good = conds < 1e10
    if np.any(good):
        x0[good] = np.linalg.solve(lhs[good], g[good][:, :, None])[:, :, 0]
    for i in np.nonzero(~good)[0]:
        try:
            cond = np.linalg.cond(lhs[i])
        except np.linalg.LinAlgError:  # pragma: no cover
            cond = np.inf
        if cond < 1e10:
            x0[i] = np.linalg.solve(lhs[i], g[i])
        else:
            sol, *_ = np.linalg.lstsq(lhs[i], g[i], rcond=1e-10)
            resid = np.linalg.norm(lhs[i] @ sol - g[i])
            if resid > 1e-8 * max(1.0, np.linalg.norm(g[i])):
                raise ValueError(
                    f"no periodic response at omega = {omega[i]:.6g}: the plant resonates at a "
                    "harmonic of the oscillation (or has an integrator fed a non-zero mean)"
                )
            x0[i] = sol
    z0 = np.concatenate([x0, np.broadcast_to(rest[n:], (M, 5))], axis=1)
    q_end = (Phi @ z0[:, :, None])[:, n + 4, 0]
    ybar = q_end / _TWO_PI
    # evaluate: locate the segment of each angle and propagate from its start
    for k, seg in enumerate(segments):
        sel = seg_idx == k
        if not np.any(sel):
            continue
        rows = np.nonzero(sel)[0]
        zk = (starts_maps[k] @ z0[:, :, None])[:, :, 0]  # state at the segment start
        dth = th[sel] - seg.start
        Ek = Ee[k] if Ee[k] is not None else expm_batch(Ws[k][rows] * dth[:, None, None])
        z = (Ek @ zk[rows][:, :, None])[:, :, 0]
        x = z[:, :n]
        thv, cv, sv = z[:, n], z[:, n + 1], z[:, n + 2]
        u = seg.c0 + seg.c1 * thv + seg.c2 * cv + seg.c3 * sv
        xs[sel] = x
        y[sel] = x @ ss.C - ybar[rows]
        dy[sel] = ((x @ ss.A.T) + np.outer(u, ss.B)) @ ss.C / omega[rows]
    return y, dy, xs
