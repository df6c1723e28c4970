"""``solve_ivp``'s driver loop for this package's float solvers (:func:`integrate`).

``scipy.integrate.solve_ivp`` wraps every step in numpy work that costs more than a step of
:class:`~nlservo.hardware._radau.SmallRadau` or :class:`~nlservo.hardware._dop853.SmallDOP853`
on a one- to four-state circuit: a ``DenseOutput`` object per step, the event functions' signs
compared as arrays, and an ``OdeSolution`` that evaluates its steps one Python call at a time.
:func:`integrate` runs the same loop (the same steps, the same event location by ``brentq`` on
the step's interpolant, the same time stamps and the same segment choice) and keeps each step's
interpolation coefficients in arrays; :class:`StepDense` evaluates all steps at once
(``tests/hardware/test_drive.py`` compares both with ``solve_ivp``).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right

import numpy as np
from scipy.integrate import solve_ivp
from scipy.integrate._ivp.base import ConstantDenseOutput
from scipy.integrate._ivp.ivp import MESSAGES, OdeResult, handle_events, prepare_events
from scipy.integrate._ivp.radau import RadauDenseOutput
from scipy.integrate._ivp.rk import Dop853DenseOutput

from ._dop853 import SmallDOP853
from ._radau import SmallRadau

__all__ = ["StepDense", "integrate"]


class StepDense:
    """The dense output of a run of :func:`integrate` (``scipy``'s ``OdeSolution``, batched).

    Each step keeps scipy's interpolant coefficients: Radau's collocation polynomial
    ``y_old + Q (x, x^2, x^3)`` or DOP853's nested form, ``x = (t - t_old) / h``. A call picks
    the step as ``OdeSolution`` does (the lower step at a shared time stamp) and evaluates all
    the times of a call in one set of array operations.

    Parameters
    ----------
    ts : array_like
        Time stamps, increasing, one more than the steps.
    kind : {"radau", "dop853"}
        The interpolant.
    t_old, h : array_like
        Start and length of each step (``h = 1`` for a step of zero length).
    y_old : array_like
        State at each step's start, shape ``(steps, n)``.
    coef : array_like
        ``Q`` (``(steps, n, 3)``) or ``F`` (``(steps, 7, n)``); the rows of the steps in
        ``pending`` are placeholders.
    pending : dict, optional
        DOP853 only: ``{step: (dense, args)}`` for steps whose coefficients are computed when
        a call first reads them, as ``F = dense(*args)`` (``SmallDOP853``'s dense-output
        stages: the same function on the same numbers as at the step, hence the same ``F``).
        A run whose first half is never read skips three right-hand sides per unread step.
    """

    def __init__(self, ts, kind: str, t_old, h, y_old, coef, *, pending=None) -> None:
        if kind not in ("radau", "dop853"):
            raise ValueError(f"kind must be 'radau' or 'dop853', got {kind!r}")
        if pending and kind != "dop853":
            raise ValueError("pending coefficients are for kind 'dop853' only")
        self.ts = np.asarray(ts, dtype=float)
        self.kind = kind
        self.t_old = np.asarray(t_old, dtype=float)
        self.h = np.asarray(h, dtype=float)
        self.y_old = np.asarray(y_old, dtype=float)
        self.coef = np.asarray(coef, dtype=float)
        self.n_segments = self.t_old.size
        if self.ts.shape != (self.n_segments + 1,):
            raise ValueError("Numbers of time stamps and interpolants don't match.")
        self.t_min, self.t_max = float(self.ts[0]), float(self.ts[-1])
        self.ascending = True
        self._ts_list = self.ts.tolist()
        self._pending = dict(pending) if pending else {}

    def _fill(self, steps) -> None:
        """Compute the pending coefficients of ``steps`` (int or index array)."""
        if not self._pending:
            return
        for k in np.unique(np.asarray(steps)).tolist():
            job = self._pending.pop(k, None)
            if job is not None:
                dense, args = job
                self.coef[k] = dense(*args)

    def _segments(self, t: np.ndarray) -> np.ndarray:
        s = np.searchsorted(self.ts, t, side="left") - 1
        s = np.clip(s, 0, self.n_segments - 1)
        self._fill(s)
        return s

    def __call__(self, t):
        """The state at ``t`` (float: shape ``(n,)``; 1-D array: shape ``(n, len(t))``)."""
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            return self._single(float(t))
        if t.ndim != 1:
            raise ValueError("`t` must be a float or a 1-D array.")
        s = self._segments(t)
        x = (t - self.t_old[s]) / self.h[s]
        if self.kind == "radau":
            q = self.coef[s]  # (m, n, 3)
            x2 = x * x
            p = (x[:, None], x2[:, None], (x2 * x)[:, None])
            y = q[:, :, 0] * p[0] + q[:, :, 1] * p[1] + q[:, :, 2] * p[2]
        else:
            f = self.coef[s]  # (m, 7, n)
            xc = x[:, None]
            y = np.zeros((t.size, self.y_old.shape[1]))
            for i in range(f.shape[1] - 1, -1, -1):
                y += f[:, i]
                if (f.shape[1] - 1 - i) % 2 == 0:
                    y *= xc
                else:
                    y *= 1 - xc
        y += self.y_old[s]
        return y.T

    def _single(self, t: float) -> np.ndarray:
        k = min(max(bisect_left(self._ts_list, t) - 1, 0), self.n_segments - 1)
        if k in self._pending:
            self._fill(k)
        x = (t - self.t_old[k]) / self.h[k]
        if self.kind == "radau":
            q = self.coef[k]
            x2 = x * x
            return q[:, 0] * x + q[:, 1] * x2 + q[:, 2] * (x2 * x) + self.y_old[k]
        f = self.coef[k]
        y = np.zeros(self.y_old.shape[1])
        for i in range(f.shape[0] - 1, -1, -1):
            y += f[i]
            if (f.shape[0] - 1 - i) % 2 == 0:
                y *= x
            else:
                y *= 1 - x
        return y + self.y_old[k]


def _step_coefficients(solver, want: bool):
    """The last step's interpolant coefficients (lists) and a factory of its DenseOutput."""
    t_old, t = solver.t_old, solver.t
    n = solver.n
    if t == t_old:  # a step of zero length: the constant interpolant
        y = list(solver._yl)
        if isinstance(solver, SmallRadau):
            return y, [[0.0] * 3 for _ in range(n)], 1.0
        return y, [[0.0] * n for _ in range(7)], 1.0
    if isinstance(solver, SmallRadau):
        return solver._yold_l, solver._Q, t - t_old
    if not want:
        return None
    F = solver._dense(
        solver._lf, t_old, solver._yold_l, solver._yl, solver._fl, solver._Kl, solver.h_previous
    )
    solver.nfev += 3
    return solver._yold_l, F, t - t_old


def _dense_object(solver, coefs):
    yo, c, _ = coefs
    if solver.t == solver.t_old:
        return ConstantDenseOutput(solver.t_old, solver.t, np.array(solver._yl))
    if isinstance(solver, SmallRadau):
        return RadauDenseOutput(solver.t_old, solver.t, np.array(yo), np.array(c))
    return Dop853DenseOutput(solver.t_old, solver.t, np.array(yo), np.array(c))


def integrate(
    fun,
    t_span,
    y0,
    method,
    *,
    t_eval=None,
    dense_output: bool = False,
    events=None,
    args=None,
    **options,
) -> OdeResult:
    """``scipy.integrate.solve_ivp`` for :class:`SmallRadau` and :class:`SmallDOP853`.

    The same arguments and result as ``solve_ivp`` (forward in time); ``sol`` is a
    :class:`StepDense`. The steps are the solver's own, events are located by scipy's
    ``handle_events`` on the step's interpolant, so ``t``, ``y``, ``t_events`` and
    ``y_events`` are ``solve_ivp``'s; the dense output agrees with ``OdeSolution`` to
    rounding (the same polynomials, summed by numpy in another order for Radau).

    Parameters
    ----------
    fun, t_span, y0
        As for ``solve_ivp``.
    method : type or str
        ``SmallRadau`` or ``SmallDOP853`` (or a subclass); any other method is handed to
        ``solve_ivp`` unchanged.
    t_eval, dense_output, events, args, **options
        As for ``solve_ivp`` (``t_eval`` only without ``dense_output``).

    Returns
    -------
    scipy.integrate._ivp.ivp.OdeResult

    Raises
    ------
    ValueError
        For a backward ``t_span`` or ``t_eval`` with ``dense_output`` (the float solvers).

    Examples
    --------
    >>> import math
    >>> from scipy.integrate import solve_ivp
    >>> f = lambda t, y: [y[1], -y[0]]
    >>> a = integrate(f, (0.0, 3.0), [1.0, 0.0], SmallDOP853, rtol=1e-10, atol=1e-12,
    ...               dense_output=True, list_fun=f)
    >>> b = solve_ivp(f, (0.0, 3.0), [1.0, 0.0], method=SmallDOP853, rtol=1e-10, atol=1e-12,
    ...               dense_output=True, list_fun=f)
    >>> bool((a.t == b.t).all()), bool(abs(a.sol(2.5)[0] - b.sol(2.5)[0]) < 1e-15)
    (True, True)
    """
    if not (isinstance(method, type) and issubclass(method, (SmallRadau, SmallDOP853))):
        # another solver (scipy's own classes, as the benchmarks compare): solve_ivp itself
        return solve_ivp(
            fun, t_span, y0, method=method, t_eval=t_eval, dense_output=dense_output,
            events=events, args=args, **options,
        )  # fmt: skip
    t0, tf = map(float, t_span)
    if not tf > t0:
        raise ValueError("integrate runs forward in time: t_span[1] must exceed t_span[0]")
    if t_eval is not None and dense_output:
        raise ValueError("t_eval and dense_output together are not supported")
    if args is not None:
        user_fun = fun

        def fun(t, x):
            return user_fun(t, x, *args)

    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        if t_eval.ndim != 1:
            raise ValueError("`t_eval` must be 1-dimensional.")
        if np.any(t_eval < t0) or np.any(t_eval > tf):
            raise ValueError("Values in `t_eval` are not within `t_span`.")
        if np.any(np.diff(t_eval) <= 0):
            raise ValueError("Values in `t_eval` are not properly sorted.")
        t_eval_i = 0
        t_eval_l = t_eval.tolist()

    solver = method(fun, t0, y0, tf, **options)
    if t_eval is None:
        ts = [t0]
        ys = [np.asarray(y0, dtype=float).tolist()]
    else:
        ts, ys = [], []
    seg_t_old, seg_h, seg_y, seg_c = [], [], [], []
    # DOP853's dense-output stages wait until the interpolant is read (pending steps)
    lazy = dense_output and isinstance(solver, SmallDOP853)
    pending = {}
    empty_f = [[0.0] * solver.n for _ in range(7)]

    if events is not None:
        events, max_events, event_dir = prepare_events(events)
        dirs = event_dir.tolist()
        event_count = np.zeros(len(events))
        if args is not None:
            events = [lambda t, x, event=event: event(t, x, *args) for event in events]
        g = [event(t0, y0) for event in events]
        t_events = [[] for _ in events]
        y_events = [[] for _ in events]
    else:
        t_events = y_events = None

    status = None
    message = None
    while status is None:
        message = solver.step()
        if solver.status == "finished":
            status = 0
        elif solver.status == "failed":
            status = -1
            break
        t_old, t = solver.t_old, solver.t
        coefs = _step_coefficients(solver, dense_output and not lazy)
        y = solver._yl
        if events is not None:
            y_arr = solver.y
            g_new = [event(t, y_arr) for event in events]
            active = []
            for i, (a, b, d) in enumerate(zip(g, g_new, dirs, strict=True)):
                up = a <= 0 and b >= 0
                down = a >= 0 and b <= 0
                if (up and d > 0) or (down and d < 0) or ((up or down) and d == 0):
                    active.append(i)
            if active:
                if coefs is None:
                    coefs = _step_coefficients(solver, True)
                sol = _dense_object(solver, coefs)
                active = np.array(active)
                event_count[active] += 1
                root_indices, roots, terminate = handle_events(
                    sol, events, active, event_count, max_events, t_old, t
                )
                for e, te in zip(root_indices, roots, strict=True):
                    t_events[e].append(te)
                    y_events[e].append(sol(te))
                if terminate:
                    status = 1
                    t = roots[-1]
                    y = sol(t).tolist()
            g = g_new
        if t_eval is None:
            if not (len(ts) > 1 and ts[-1] == t and dense_output):
                ts.append(t)
                ys.append(y)
                if dense_output:
                    if coefs is None:  # a DOP853 step: its three stages when read
                        pending[len(seg_c)] = (
                            solver._dense,
                            (solver._lf, t_old, solver._yold_l, solver._yl, solver._fl,
                             solver._Kl, solver.h_previous),
                        )  # fmt: skip
                        solver.nfev += 3  # counted at the step, as solve_ivp does
                        coefs = solver._yold_l, empty_f, t - t_old
                    yo, c, h = coefs
                    seg_t_old.append(t_old)
                    seg_h.append(h)
                    seg_y.append(yo)
                    seg_c.append(c)
        else:
            t_eval_i_new = bisect_right(t_eval_l, t)  # the value equal to t is included
            if t_eval_i_new > t_eval_i:
                if coefs is None:
                    coefs = _step_coefficients(solver, True)
                step = t_eval[t_eval_i:t_eval_i_new]
                ts.append(step)
                ys.append(_dense_object(solver, coefs)(step))
                t_eval_i = t_eval_i_new

    message = MESSAGES.get(status, message)
    if t_events is not None:
        t_events = [np.asarray(te) for te in t_events]
        y_events = [np.asarray(ye) for ye in y_events]
    if t_eval is None:
        ts_arr = np.array(ts)
        ys_arr = np.array(ys, dtype=float).T
    elif ts:
        ts_arr = np.hstack(ts)
        ys_arr = np.hstack(ys)
    else:
        ts_arr, ys_arr = np.zeros(0), np.zeros((solver.n, 0))
    sol = None
    if dense_output:
        kind = "radau" if isinstance(solver, SmallRadau) else "dop853"
        sol = StepDense(ts_arr, kind, seg_t_old, seg_h, seg_y, seg_c, pending=pending)
    return OdeResult(
        t=ts_arr,
        y=ys_arr,
        sol=sol,
        t_events=t_events,
        y_events=y_events,
        nfev=solver.nfev,
        njev=solver.njev,
        nlu=solver.nlu,
        status=status,
        message=message,
        success=status >= 0,
    )
