"""scipy's DOP853 (Dormand-Prince 8(5,3)) written out in Python floats for small systems.

``scipy.integrate.DOP853`` combines its twelve stages with ``numpy.dot`` on arrays of two to
four numbers; for the circuit loops of this package (2 to 4 states, a cheap right-hand side)
the per-call overhead of numpy is most of the work. :class:`SmallDOP853` takes the same steps:
the same tableau, error estimate, step-size control and dense output (the three extra stages
and scipy's ``Dop853DenseOutput``). Each stage's combination of the earlier stages is written
out as straight-line float arithmetic for the system's size (generated once per size from
scipy's own coefficient tables, zero coefficients left out), so a step costs little more than
its right-hand side evaluations.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import DOP853
from scipy.integrate._ivp import dop853_coefficients as _dc
from scipy.integrate._ivp import rk as _rk
from scipy.integrate._ivp.rk import Dop853DenseOutput

__all__ = ["SmallDOP853"]

_NS = _dc.N_STAGES  # 12 stages; K[12] is f at the new point
_SAFETY = float(_rk.SAFETY)
_MIN_FACTOR = float(_rk.MIN_FACTOR)
_MAX_FACTOR = float(_rk.MAX_FACTOR)


def _lin(coef, j: int) -> str:
    """``sum_k coef[k] K[k][j]`` as source (``np.dot(K.T, coef)``), zero coefficients left out."""
    terms = [f"{float(a)!r} * K{k}_{j}" for k, a in enumerate(coef) if a != 0.0]
    return " + ".join(terms) if terms else "0.0"


def _names(prefix: str, n: int) -> str:
    return ", ".join(f"{prefix}_{j}" for j in range(n)) + ","


def _source(n: int) -> str:
    """Source of the step and dense-output functions for ``n`` states (scipy's ``rk_step``,
    ``DOP853._estimate_error_norm``'s sums and ``DOP853._dense_output_impl``)."""
    J = range(n)
    A, C = _dc.A, _dc.C
    lines = ["def rk_step(fun, t, y, f, h):"]
    lines.append(f"    {_names('y', n)} = y")
    lines.append(f"    {_names('K0', n)} = f")
    for s in range(1, _NS):
        arg = ", ".join(f"y_{j} + ({_lin(A[s, :s], j)}) * h" for j in J)
        lines.append(f"    {_names(f'K{s}', n)} = fun(t + {float(C[s])!r} * h, [{arg}])")
    y_new = ", ".join(f"y_{j} + h * ({_lin(_dc.B, j)})" for j in J)
    lines.append(f"    y_new = [{y_new}]")
    lines.append("    f_new = fun(t + h, y_new)")
    lines.append(f"    {_names(f'K{_NS}', n)} = f_new")
    lines.append(f"    e5 = [{', '.join(_lin(_dc.E5, j) for j in J)}]")
    lines.append(f"    e3 = [{', '.join(_lin(_dc.E3, j) for j in J)}]")
    stages = ", ".join(f"({_names(f'K{k}', n)})" for k in range(_NS + 1))
    lines.append(f"    return y_new, f_new, [{stages}], e5, e3")
    lines.append("")
    lines.append("def dense(fun, t_old, y_old, y, f_new, K, h):")
    unpack = ", ".join("(" + _names(f"K{k}", n) + ")" for k in range(_NS + 1))
    lines.append(f"    {unpack}, = K")
    lines.append(f"    {_names('yo', n)} = y_old")
    lines.append(f"    {_names('y', n)} = y")
    for i in range(len(_dc.C) - _NS - 1):
        s = _NS + 1 + i
        arg = ", ".join(f"yo_{j} + ({_lin(A[s, :s], j)}) * h" for j in J)
        lines.append(f"    {_names(f'K{s}', n)} = fun(t_old + {float(C[s])!r} * h, [{arg}])")
    lines.append(f"    d = [{', '.join(f'y_{j} - yo_{j}' for j in J)}]")
    lines.append(f"    {_names('d', n)} = d")
    rows = [
        "d",
        f"[{', '.join(f'h * K0_{j} - d_{j}' for j in J)}]",
        f"[{', '.join(f'2 * d_{j} - h * (f_new[{j}] + K0_{j})' for j in J)}]",
    ]
    rows += [f"[{', '.join(f'h * ({_lin(row, j)})' for j in J)}]" for row in _dc.D]
    lines.append(f"    return [{', '.join(rows)}]")
    return "\n".join(lines) + "\n"


_COMPILED: dict[int, tuple[Callable, Callable]] = {}


def _functions(n: int) -> tuple[Callable, Callable]:
    """The compiled step and dense-output functions for ``n`` states (cached)."""
    hit = _COMPILED.get(n)
    if hit is None:
        namespace: dict = {}
        exec(compile(_source(n), f"<SmallDOP853, {n} states>", "exec"), namespace)  # noqa: S102
        hit = _COMPILED[n] = (namespace["rk_step"], namespace["dense"])
    return hit


class SmallDOP853(DOP853):
    """scipy's DOP853 step by step in Python floats (pass as ``solve_ivp(method=SmallDOP853)``).

    The same tableau, 5th/3rd-order error estimate, step-size control and dense output as
    ``method="DOP853"``; the sums are taken in Python instead of BLAS, so the results agree
    with scipy's to rounding (``tests/hardware/test_dop853.py`` checks it).

    Parameters
    ----------
    fun, t0, y0, t_bound
        As for ``scipy.integrate.DOP853``.
    list_fun : callable, optional
        The right-hand side on lists of floats, ``list_fun(t, y_list) -> list``. Default:
        ``fun`` wrapped (an array in, a list out).
    **kwargs
        ``DOP853``'s options (``rtol``, ``atol``, ``max_step``, ``first_step``).

    Raises
    ------
    ValueError
        For a complex ``y0``.

    References
    ----------
    E. Hairer, S. P. Norsett and G. Wanner, *Solving Ordinary Differential Equations I*,
    Sec. II.10 (the method scipy implements).

    Examples
    --------
    >>> from scipy.integrate import solve_ivp
    >>> f = lambda t, y: [y[1], -y[0]]
    >>> sol = solve_ivp(f, (0.0, 10.0), [1.0, 0.0], method=SmallDOP853, rtol=1e-10, atol=1e-12)
    >>> bool(abs(sol.y[0, -1] - math.cos(10.0)) < 1e-9)
    True
    """

    def __init__(self, fun, t0, y0, t_bound, *, list_fun=None, **kwargs) -> None:
        super().__init__(fun, t0, y0, t_bound, **kwargs)
        if np.iscomplexobj(self.y):
            raise ValueError("SmallDOP853 integrates real systems only")
        if list_fun is None:
            single = self.fun_single

            def list_fun(t, y):
                return single(t, np.array(y)).tolist()

        self._lf = list_fun
        self._rk, self._dense = _functions(self.n)
        self._dir = float(self.direction)
        self._atol_l = np.broadcast_to(np.asarray(self.atol, dtype=float), (self.n,)).tolist()
        self._yl = self.y.tolist()
        self._fl = self.f.tolist()
        self._Kl = None
        self._yold_l = None

    def _step_impl(self):
        # scipy.integrate._ivp.rk.RungeKutta._step_impl
        t = self.t
        y = self._yl
        direction = self._dir
        max_step = self.max_step
        rtol = self.rtol
        atol = self._atol_l
        exponent = self.error_exponent
        n = self.n

        min_step = 10 * abs(math.nextafter(t, direction * math.inf) - t)
        if self.h_abs > max_step:
            h_abs = max_step
        elif self.h_abs < min_step:
            h_abs = min_step
        else:
            h_abs = self.h_abs

        step_accepted = False
        step_rejected = False
        while not step_accepted:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            h = h_abs * direction
            t_new = t + h
            if direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound
            h = t_new - t
            h_abs = abs(h)

            y_new, f_new, K, e5, e3 = self._rk(self._lf, t, y, self._fl, h)
            self.nfev += _NS
            # DOP853._estimate_error_norm
            s5 = 0.0
            s3 = 0.0
            for a, b, u, v, tol in zip(e5, e3, y, y_new, atol, strict=True):
                sc = tol + max(abs(u), abs(v)) * rtol
                a /= sc
                b /= sc
                s5 += a * a
                s3 += b * b
            if s5 == 0 and s3 == 0:
                error_norm = 0.0
            else:
                error_norm = h_abs * s5 / math.sqrt((s5 + 0.01 * s3) * n)
            if error_norm < 1:
                if error_norm == 0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * error_norm**exponent)
                if step_rejected:
                    factor = min(1, factor)
                h_abs *= factor
                step_accepted = True
            else:
                h_abs *= max(_MIN_FACTOR, _SAFETY * error_norm**exponent)
                step_rejected = True

        self.h_previous = h
        self._yold_l = y
        self.t = t_new
        self._yl = y_new
        self.y = np.array(y_new)
        self.h_abs = h_abs
        self._fl = f_new
        self._Kl = K
        return True, None

    def _dense_output_impl(self):
        # DOP853._dense_output_impl: three more stages, then the interpolant's coefficients
        F = self._dense(
            self._lf, self.t_old, self._yold_l, self._yl, self._fl, self._Kl, self.h_previous
        )
        self.nfev += len(_dc.C) - _NS - 1
        return Dop853DenseOutput(self.t_old, self.t, np.array(self._yold_l), np.array(F))
