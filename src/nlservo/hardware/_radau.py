"""scipy's Radau IIA solver in Python floats for the small circuit models (:class:`SmallRadau`).

``scipy.integrate.Radau`` factors and solves its small Newton systems through
``scipy.linalg.lu_factor`` and ``lu_solve`` on numpy arrays; for the 1- to 8-state circuit
models of this package that per-call overhead costs more than the arithmetic. SmallRadau takes
the same steps, Jacobians and LU factorisations as scipy's ``method="Radau"`` on Python lists
(tests/hardware/test_radau.py compares them step by step).
"""

from __future__ import annotations

import cmath
import math
from warnings import warn

import numpy as np
from scipy.integrate import Radau
from scipy.integrate._ivp import common as _common
from scipy.integrate._ivp import radau as _sr
from scipy.integrate._ivp.radau import RadauDenseOutput
from scipy.linalg import LinAlgWarning
from scipy.sparse import issparse

__all__ = ["SmallRadau"]


# scipy's Radau IIA constants (scipy.integrate._ivp.radau), as Python floats
_C = [float(c) for c in _sr.C]
_E = [float(e) for e in _sr.E]
_MU_REAL = float(_sr.MU_REAL)
_MU_COMPLEX = complex(_sr.MU_COMPLEX)
_T = _sr.T.tolist()
_TI = _sr.TI.tolist()
_TI_REAL = _sr.TI_REAL.tolist()
_TI_COMPLEX = [complex(v) for v in _sr.TI_COMPLEX]
_P = _sr.P.tolist()
_NEWTON_MAXITER = _sr.NEWTON_MAXITER
_MIN_FACTOR = float(_sr.MIN_FACTOR)
_MAX_FACTOR = float(_sr.MAX_FACTOR)
_GENERATED_MAX = 8  # larger systems keep the list code
_EPS = float(_common.EPS)
_NUM_JAC_DIFF_REJECT = float(_common.NUM_JAC_DIFF_REJECT)
_NUM_JAC_DIFF_SMALL = float(_common.NUM_JAC_DIFF_SMALL)
_NUM_JAC_DIFF_BIG = float(_common.NUM_JAC_DIFF_BIG)
_NUM_JAC_MIN_FACTOR = float(_common.NUM_JAC_MIN_FACTOR)
_NUM_JAC_FACTOR_INCREASE = float(_common.NUM_JAC_FACTOR_INCREASE)
_NUM_JAC_FACTOR_DECREASE = float(_common.NUM_JAC_FACTOR_DECREASE)


def _lu_factor(a: list[list]) -> tuple[list[list], list[int]]:
    """Gaussian elimination with partial pivoting (getrf's choice: largest ``|re| + |im|``),
    in place on a small dense matrix given as rows; refuses infs and NaNs as ``lu_factor``."""
    n = len(a)
    for row in a:
        for v in row:
            if not cmath.isfinite(v):
                raise ValueError("array must not contain infs or NaNs")
    piv = list(range(n))
    for k in range(n):
        p, best = k, -1.0
        for i in range(k, n):
            v = a[i][k]
            m = abs(v.real) + abs(v.imag)
            if m > best:
                p, best = i, m
        if p != k:
            a[k], a[p] = a[p], a[k]
            piv[k], piv[p] = piv[p], piv[k]
        d = a[k][k]
        if d == 0:
            warn(
                f"Diagonal number {k + 1} is exactly zero. Singular matrix.",
                LinAlgWarning,
                stacklevel=3,
            )
            continue
        rk = a[k]
        for i in range(k + 1, n):
            ri = a[i]
            m = ri[k] / d
            ri[k] = m
            if m != 0:
                for j in range(k + 1, n):
                    ri[j] -= m * rk[j]
    return a, piv


def _lu_solve(lu: tuple[list[list], list[int]], b: list) -> list:
    """Solve with :func:`_lu_factor`'s factors; refuses infs and NaNs as ``lu_solve``."""
    a, piv = lu
    for v in b:
        if not cmath.isfinite(v):
            raise ValueError("array must not contain infs or NaNs")
    n = len(a)
    x = [b[p] for p in piv]
    for i in range(1, n):
        ri = a[i]
        s = x[i]
        for j in range(i):
            s -= ri[j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        ri = a[i]
        s = x[i]
        for j in range(i + 1, n):
            s -= ri[j] * x[j]
        x[i] = s / ri[i]
    return x


def _factor_source(n: int) -> str:
    """Source of :meth:`SmallRadau._factor` for ``n`` states written out: the two matrices
    ``MU / h - J`` built entry by entry and :func:`_lu_factor` on each, its pivot search,
    row swaps and elimination unrolled for the size (the same operations in the same order,
    so the same factors and pivots; the rows are local names, swapped by rebinding)."""
    J = range(n)
    L = ["def factor(Jl, mr, mc):"]
    a = L.append
    for i in J:
        a(f"    {', '.join(f'J_{i}_{j}' for j in J)}, = Jl[{i}]")
    for tag, diag, zero, check in (("r", "mr", "0.0", "isfinite"), ("c", "mc", "0j", "cisfinite")):
        for i in J:
            ents = ", ".join(f"{diag if i == j else zero} - J_{i}_{j}" for j in J)
            a(f"    r{i} = [{ents}]")
        fin = " and ".join(f"{check}(r{i}[{j}])" for i in J for j in J)
        a(f"    if not ({fin}):")
        a("        raise ValueError('array must not contain infs or NaNs')")
        a(f"    {', '.join(f'p{i}' for i in J)}, = {', '.join(str(i) for i in J)},")
        for k in range(n - 1):  # the last column has one candidate: no search
            a(f"    p, best = {k}, -1.0")
            for i in range(k, n):
                a(f"    v = r{i}[{k}]")
                a("    m = abs(v.real) + abs(v.imag)")
                a("    if m > best:")
                a(f"        p, best = {i}, m")
            for i in range(k + 1, n):
                a(f"    {'if' if i == k + 1 else 'elif'} p == {i}:")
                a(f"        r{k}, r{i} = r{i}, r{k}")
                a(f"        p{k}, p{i} = p{i}, p{k}")
            a(f"    d = r{k}[{k}]")
            a("    if d == 0:")
            a(f"        singular({k})")
            a("    else:")
            for i in range(k + 1, n):
                a(f"        m = r{i}[{k}] / d")
                a(f"        r{i}[{k}] = m")
                a("        if m != 0:")
                for j in range(k + 1, n):
                    a(f"            r{i}[{j}] -= m * r{k}[{j}]")
        a(f"    if r{n - 1}[{n - 1}] == 0:")
        a(f"        singular({n - 1})")
        rows = ", ".join(f"r{i}" for i in J)
        piv = ", ".join(f"p{i}" for i in J)
        a(f"    lu_{tag} = [{rows}], [{piv}]")
    a("    return lu_r, lu_c")
    return "\n".join(L) + "\n"


def _step_parts_source(n: int) -> str:
    """Source of three pieces of :meth:`SmallRadau._step_impl` for ``n`` states written out
    (the same operations in the same order as the list code): ``extrapolate``, the last
    step's collocation polynomial at the new stages (the Newton start ``Z0``);
    ``estimate``, the new state, the embedded error (its LU solve's substitutions included),
    its scale and norm; ``polynomial``, the accepted step's dense-output coefficients."""
    J = range(n)

    def vec(fmt: str) -> str:
        return ", ".join(fmt.format(j=j) for j in J)

    def names(prefix: str) -> str:
        return ", ".join(f"{prefix}_{j}" for j in J) + ","

    L = ["def extrapolate(Q, yo, y, t, h, t0, h0):"]
    a = L.append
    for j in J:
        a(f"    q{j}_0, q{j}_1, q{j}_2 = Q[{j}]")
    a(f"    {names('yo')} = yo")
    a(f"    {names('y')} = y")
    rows = []
    for i in range(3):
        a(f"    x = (t + h * C{i} - t0) / h0")
        a("    x2 = x * x")
        a("    x3 = x2 * x")
        a(f"    z{i} = [" + vec("q{j}_0 * x + q{j}_1 * x2 + q{j}_2 * x3 + yo_{j} - y_{j}") + "]")
        rows.append(f"z{i}")
    a(f"    return [{', '.join(rows)}]")
    a("")
    a("def estimate(lu_r, y, f, Z, h, atol, rtol):")
    a("    ar, pr = lu_r")
    for i in J:
        a(f"    {', '.join(f'a_{i}_{j}' for j in J)}, = ar[{i}]")
    a(f"    {names('p')} = pr")
    a(f"    {names('y')} = y")
    a(f"    {names('f')} = f")
    for i in range(3):
        a(f"    {names(f'z{i}')} = Z[{i}]")
    a("    y_new = [" + vec("y_{j} + z2_{j}") + "]")
    a(f"    {names('yn')} = y_new")
    a("    ZE = [" + vec("(z0_{j} * E0 + z1_{j} * E1 + z2_{j} * E2) / h") + "]")
    a(f"    {names('ze')} = ZE")
    a(f"    {names('b')} = " + vec("f_{j} + ze_{j}"))
    a(f"    if not ({' and '.join(f'isfinite(b_{j})' for j in J)}):")
    a("        raise ValueError('array must not contain infs or NaNs')")
    a("    b = [" + vec("b_{j}") + "]")
    a(f"    {names('x')} = " + vec("b[p_{j}]"))
    for i in range(1, n):
        a(f"    x_{i} = x_{i}" + "".join(f" - a_{i}_{j} * x_{j}" for j in range(i)))
    for i in range(n - 1, -1, -1):
        sub = "".join(f" - a_{i}_{j} * x_{j}" for j in range(i + 1, n))
        a(f"    x_{i} = (x_{i}{sub}) / a_{i}_{i}")
    a(f"    {names('at')} = atol")
    a("    scale = [" + vec("at_{j} + max(abs(y_{j}), abs(yn_{j})) * rtol") + "]")
    a(f"    {names('s')} = scale")
    a("    ss = 0.0")
    for j in J:
        a(f"    q = x_{j} / s_{j}")
        a("    ss += q * q")
    a(f"    return y_new, ZE, [{vec('x_{j}')}], scale, sqrt(ss) / sqrt({n})")
    a("")
    a("def polynomial(Z):")
    for i in range(3):
        a(f"    {names(f'z{i}')} = Z[{i}]")
    rows = ", ".join(
        "[" + ", ".join(f"z0_{j} * P0{k} + z1_{j} * P1{k} + z2_{j} * P2{k}" for k in range(3)) + "]"
        for j in J
    )
    a(f"    return [{rows}]")
    return "\n".join(L) + "\n"


_STEP_PARTS: dict = {}


def _step_parts(n: int):
    """The compiled :func:`_step_parts_source` for ``n`` states (cached)."""
    hit = _STEP_PARTS.get(n)
    if hit is None:
        env = {"C0": _C[0], "C1": _C[1], "C2": _C[2], "E0": _E[0], "E1": _E[1], "E2": _E[2]}
        env.update(isfinite=cmath.isfinite, sqrt=math.sqrt)
        env.update({f"P{i}{k}": _P[i][k] for i in range(3) for k in range(3)})
        code = compile(_step_parts_source(n), f"<SmallRadau step, {n} states>", "exec")
        exec(code, env)  # noqa: S102
        hit = _STEP_PARTS[n] = (env["extrapolate"], env["estimate"], env["polynomial"])
    return hit


def _singular(k: int) -> None:
    # _lu_factor's warning for an exactly zero pivot (its frame depth: _factor's caller)
    warn(
        f"Diagonal number {k + 1} is exactly zero. Singular matrix.",
        LinAlgWarning,
        stacklevel=4,
    )


_FACTOR: dict = {}


def _factor_function(n: int):
    """The compiled :func:`_factor_source` for ``n`` states (cached)."""
    hit = _FACTOR.get(n)
    if hit is None:
        env = {"isfinite": cmath.isfinite, "cisfinite": cmath.isfinite, "singular": _singular}
        code = compile(_factor_source(n), f"<SmallRadau factor, {n} states>", "exec")
        exec(code, env)  # noqa: S102
        hit = _FACTOR[n] = env["factor"]
    return hit


def _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old) -> float:
    # scipy.integrate._ivp.radau.predict_factor, with 0 ** -0.25 = inf as numpy gives it
    if error_norm_old is None or h_abs_old is None or error_norm == 0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** 0.25
    return min(1.0, multiplier) * (math.inf if error_norm == 0 else error_norm**-0.25)


def _collocation_source(n: int) -> str:
    """Source of :meth:`SmallRadau._collocation` for ``n`` states written out: the same
    operations in the same order as the list code (the LU solves' substitutions included),
    on local floats instead of lists."""
    J = range(n)

    def vec(fmt: str) -> str:
        return ", ".join(fmt.format(j=j) for j in J)

    def names(prefix: str) -> str:
        return ", ".join(f"{prefix}_{j}" for j in J) + ","

    L = ["def collocation(fun, t, y, h, Z0, scale, tol, lu_r, lu_c):"]
    a = L.append
    a("    m_r, m_c = MU_REAL / h, MU_COMPLEX / h")
    a("    (ar, pr), (ac, pc) = lu_r, lu_c")
    for tag in ("r", "c"):
        for i in J:
            a(f"    {', '.join(f'a{tag}_{i}_{j}' for j in J)}, = a{tag}[{i}]")
        a(f"    {names('p' + tag)} = p{tag}")
    a(f"    {names('y')} = y")
    for i in range(3):
        a(f"    {names(f'z{i}')} = Z0[{i}]")
    for i in range(3):
        a(
            f"    {names(f'w{i}')} = "
            + vec(f"I{i}0 * z0_{{j}} + I{i}1 * z1_{{j}} + I{i}2 * z2_{{j}}")
        )
    a("    t0, t1, t2 = t + h * C0, t + h * C1, t + h * C2")
    a(f"    {names('q')} = " + vec("1.0 / scale[{j}]"))
    a(f"    root_size = sqrt({3 * n})")
    a("    dW_norm_old = None")
    a("    converged = False")
    a("    rate = None")
    a("    nfev = 0")
    a("    k = 0")
    a("    for k in range(NEWTON_MAXITER):")
    for i in range(3):
        a(f"        {names(f'F{i}')} = fun(t{i}, [" + vec(f"y_{{j}} + z{i}_{{j}}") + "])")
    a("        nfev += 3")
    fin = " and ".join(f"isfinite(F{i}_{j})" for i in range(3) for j in J)
    a(f"        if not ({fin}):")
    a("            break")
    for j in J:
        a(f"        fr_{j} = F0_{j} * tr0 + F1_{j} * tr1 + F2_{j} * tr2 - m_r * w0_{j}")
        a(
            f"        fc_{j} = F0_{j} * tc0 + F1_{j} * tc1 + F2_{j} * tc2"
            f" - m_c * complex(w1_{j}, w2_{j})"
        )
    for tag, fin_fn in (("r", "isfinite"), ("c", "cisfinite")):
        a(f"        if not ({' and '.join(f'{fin_fn}(f{tag}_{j})' for j in J)}):")
        a("            raise ValueError('array must not contain infs or NaNs')")
        a(f"        b = [{vec(f'f{tag}_{{j}}')}]")
        a(f"        {names('x')} = " + vec(f"b[p{tag}_{{j}}]"))
        for i in range(1, n):
            sub = "".join(f" - a{tag}_{i}_{j} * x_{j}" for j in range(i))
            a(f"        x_{i} = x_{i}{sub}")
        for i in range(n - 1, -1, -1):
            sub = "".join(f" - a{tag}_{i}_{j} * x_{j}" for j in range(i + 1, n))
            a(f"        x_{i} = (x_{i}{sub}) / a{tag}_{i}_{i}")
        a(f"        {names('d' + tag)} = " + vec("x_{j}"))
    a(f"        {names('d1')} = " + vec("dc_{j}.real"))
    a(f"        {names('d2')} = " + vec("dc_{j}.imag"))
    a("        ss = 0.0")
    for row in ("dr", "d1", "d2"):
        for j in J:
            a(f"        v = {row}_{j} * q_{j}")
            a("        ss += v * v")
    a("        dW_norm = sqrt(ss) / root_size")
    a("        if dW_norm_old is not None:")
    a("            rate = dW_norm / dW_norm_old")
    a("        if rate is not None and (")
    a("            rate >= 1 or rate ** (NEWTON_MAXITER - k) / (1 - rate) * dW_norm > tol")
    a("        ):")
    a("            break")
    for i, d in ((0, "dr"), (1, "d1"), (2, "d2")):
        a(f"        {names(f'w{i}')} = " + vec(f"w{i}_{{j}} + {d}_{{j}}"))
    for i in range(3):
        a(
            f"        {names(f'z{i}')} = "
            + vec(f"T{i}0 * w0_{{j}} + T{i}1 * w1_{{j}} + T{i}2 * w2_{{j}}")
        )
    a("        if dW_norm == 0 or (rate is not None and rate / (1 - rate) * dW_norm < tol):")
    a("            converged = True")
    a("            break")
    a("        dW_norm_old = dW_norm")
    a(
        f"    return converged, k + 1, [[{vec('z0_{j}')}], [{vec('z1_{j}')}], [{vec('z2_{j}')}]], rate, nfev"
    )
    return "\n".join(L) + "\n"


_COLLOCATION: dict = {}


def _collocation_function(n: int):
    """The compiled :func:`_collocation_source` for ``n`` states (cached)."""
    hit = _COLLOCATION.get(n)
    if hit is None:
        env = {
            "MU_REAL": _MU_REAL,
            "MU_COMPLEX": _MU_COMPLEX,
            "NEWTON_MAXITER": _NEWTON_MAXITER,
            "C0": _C[0],
            "C1": _C[1],
            "C2": _C[2],
            "tr0": _TI_REAL[0],
            "tr1": _TI_REAL[1],
            "tr2": _TI_REAL[2],
            "tc0": _TI_COMPLEX[0],
            "tc1": _TI_COMPLEX[1],
            "tc2": _TI_COMPLEX[2],
            "sqrt": math.sqrt,
            "isfinite": math.isfinite,
            "cisfinite": cmath.isfinite,
        }
        for i in range(3):
            for k in range(3):
                env[f"T{i}{k}"] = _T[i][k]
                env[f"I{i}{k}"] = _TI[i][k]
        code = compile(_collocation_source(n), f"<SmallRadau collocation, {n} states>", "exec")
        exec(code, env)  # noqa: S102
        hit = _COLLOCATION[n] = env["collocation"]
    return hit


class SmallRadau(Radau):
    """scipy's Radau IIA (order 5) algorithm, written out in Python floats for small systems.

    Pass it as ``solve_ivp(method=SmallRadau)``. For the 1- to 4-state circuit models of this
    package, scipy's ``Radau`` spends its time in the per-call overhead of numpy on arrays of
    three to twelve numbers; here the same step (the collocation system solved by simplified
    Newton iterations in the real and complex eigen-coordinates, the same convergence tests,
    the embedded error estimate, the step-size predictor, the Jacobian refresh policy and the
    finite-difference Jacobian of scipy's ``num_jac``) runs on lists of floats and ``complex``
    numbers, with a small LU of its own. The results agree with ``method="Radau"`` to
    rounding: the sums are taken in another order (BLAS against Python), so step sizes can
    differ in the last bits and, over many steps, the solutions by a small multiple of the
    tolerance (``tests/hardware/test_radau.py`` checks both).

    Parameters
    ----------
    fun, t0, y0, t_bound
        As for ``scipy.integrate.Radau``.
    list_fun : callable, optional
        The right-hand side taking and returning plain sequences of floats,
        ``list_fun(t, y_list) -> list``; it saves the array conversions. Default: ``fun``
        wrapped (an array in, a list out).
    **kwargs
        ``scipy.integrate.Radau``'s options (``rtol``, ``atol``, ``max_step``, ``jac``, ...).

    Raises
    ------
    ValueError
        For a sparse Jacobian (use scipy's ``Radau``), or infs and NaNs in an LU factorisation
        or solve (as scipy's).

    References
    ----------
    E. Hairer and G. Wanner, *Solving Ordinary Differential Equations II*, Sec. IV.8 (the
    algorithm scipy implements).

    Examples
    --------
    >>> from scipy.integrate import solve_ivp
    >>> sol = solve_ivp(lambda t, y: [-50.0 * (y[0] - math.cos(t))], (0.0, 1.0), [0.0],
    ...                 method=SmallRadau, rtol=1e-9, atol=1e-12)
    >>> ref = solve_ivp(lambda t, y: [-50.0 * (y[0] - math.cos(t))], (0.0, 1.0), [0.0],
    ...                 method="Radau", rtol=1e-9, atol=1e-12)
    >>> bool(abs(sol.y[0, -1] - ref.y[0, -1]) < 1e-9), sol.t.size == ref.t.size
    (True, True)
    """

    #: one state: the collocation system on scalars (the same operations as the list code)
    _scalar_path = True
    #: 2 to 8 states: the list code written out for the size (the same operations)
    _generated_path = True

    def __init__(self, fun, t0, y0, t_bound, *, list_fun=None, **kwargs) -> None:
        super().__init__(fun, t0, y0, t_bound, **kwargs)
        if issparse(self.J):
            raise ValueError("SmallRadau needs a dense Jacobian; use scipy's Radau")
        if np.iscomplexobj(self.y):
            raise ValueError("SmallRadau integrates real systems only")
        if list_fun is None:
            single = self.fun_single

            def list_fun(t, y):
                return single(t, np.array(y)).tolist()

        self._lf = list_fun
        # the finite-difference Jacobian in floats (scipy's num_jac, dense, no sparsity)
        self._float_num_jac = kwargs.get("jac") is None and kwargs.get("jac_sparsity") is None
        self._jac_factor_l = None if self.jac_factor is None else self.jac_factor.tolist()
        self._dir = float(self.direction)
        self._atol_l = np.broadcast_to(np.asarray(self.atol, dtype=float), (self.n,)).tolist()
        self._yl = self.y.tolist()
        self._fl = self.f.tolist()
        self._Jl = np.asarray(self.J, dtype=float).tolist()
        self._lu_r = None
        self._lu_c = None
        self._Q = None  # the last step's dense-output coefficients, n rows of 3
        self._yold_l = None

    # -- linear algebra on small lists ------------------------------------------------------
    def _factor(self, h: float):
        n, J = self.n, self._Jl
        mr, mc = _MU_REAL / h, _MU_COMPLEX / h
        if n > 1 and self._generated_path and n <= _GENERATED_MAX:
            self.nlu += 2
            return _factor_function(n)(J, mr, mc)
        a_r = [[(mr if i == j else 0.0) - J[i][j] for j in range(n)] for i in range(n)]
        a_c = [[(mc if i == j else 0j) - J[i][j] for j in range(n)] for i in range(n)]
        self.nlu += 2
        return _lu_factor(a_r), _lu_factor(a_c)

    def _jacobian(self, t: float, y: list, f: list) -> None:
        if self._float_num_jac:
            self.njev += 1
            self._Jl = self._num_jac(t, y, f)
        else:
            self._Jl = np.asarray(self.jac(t, np.array(y), np.array(f)), dtype=float).tolist()

    def _num_jac(self, t: float, y: list, f: list) -> list[list[float]]:
        """scipy's ``num_jac`` (dense) in floats: the same element-wise operations, hence the
        same Jacobian and step factors for the same right-hand side values."""
        n, fun = self.n, self._lf
        factor = self._jac_factor_l
        if factor is None:
            factor = [_EPS**0.5] * n
        else:
            factor = list(factor)
        th = self._atol_l
        y_scale = [
            (1.0 if fi >= 0 else -1.0) * max(a, abs(yi)) for fi, a, yi in zip(f, th, y, strict=True)
        ]
        h = [(yi + fa * ys) - yi for yi, fa, ys in zip(y, factor, y_scale, strict=True)]
        for i in range(n):
            while h[i] == 0:
                factor[i] *= 10
                h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]

        def column(j: int, hj: float):
            # f(y + hj e_j) - f, the index of its largest |entry|, that entry and its scale
            fn = fun(t, [yi + (hj if i == j else 0.0) for i, yi in enumerate(y)])
            d = [a - b for a, b in zip(fn, f, strict=True)]
            mags = [abs(v) for v in d]
            k = mags.index(max(mags))
            return d, mags[k], max(abs(f[k]), abs(fn[k]))

        cols = [column(j, h[j]) for j in range(n)]
        for j in range(n):
            d, max_diff, scale = cols[j]
            if max_diff < _NUM_JAC_DIFF_REJECT * scale:
                new_factor = _NUM_JAC_FACTOR_INCREASE * factor[j]
                h_new = (y[j] + new_factor * y_scale[j]) - y[j]
                d2, max_diff2, scale2 = column(j, h_new)
                if max_diff * scale2 < max_diff2 * scale:
                    factor[j] = new_factor
                    h[j] = h_new
                    cols[j] = (d2, max_diff2, scale2)
        J = [[0.0] * n for _ in range(n)]
        for j in range(n):
            d, max_diff, scale = cols[j]
            hj = h[j]
            for i in range(n):
                J[i][j] = d[i] / hj
            if max_diff < _NUM_JAC_DIFF_SMALL * scale:
                factor[j] *= _NUM_JAC_FACTOR_INCREASE
            if max_diff > _NUM_JAC_DIFF_BIG * scale:
                factor[j] *= _NUM_JAC_FACTOR_DECREASE
            factor[j] = max(factor[j], _NUM_JAC_MIN_FACTOR)
        self._jac_factor_l = factor
        return J

    def _collocation1(self, t, y, h, Z0, scale, tol, lu_r, lu_c):
        # _collocation for one state: the same operations on scalars (a 1 x 1 LU is its
        # pivot, and its solve one division)
        fun = self._lf
        m_r, m_c = _MU_REAL / h, _MU_COMPLEX / h
        T0, T1, T2 = _T
        TI0, TI1, TI2 = _TI
        tr0, tr1, tr2 = _TI_REAL
        tc0, tc1, tc2 = _TI_COMPLEX
        y0 = y[0]
        z0, z1, z2 = Z0[0][0], Z0[1][0], Z0[2][0]
        w0 = TI0[0] * z0 + TI0[1] * z1 + TI0[2] * z2
        w1 = TI1[0] * z0 + TI1[1] * z1 + TI1[2] * z2
        w2 = TI2[0] * z0 + TI2[1] * z1 + TI2[2] * z2
        t0, t1, t2 = t + h * _C[0], t + h * _C[1], t + h * _C[2]
        a_r, a_c = lu_r[0][0][0], lu_c[0][0][0]
        inv_scale = 1.0 / scale[0]
        root_size = math.sqrt(3)
        isfinite = math.isfinite
        dW_norm_old = None
        converged = False
        rate = None
        nfev = 0
        k = 0
        for k in range(_NEWTON_MAXITER):
            F0 = fun(t0, [y0 + z0])[0]
            F1 = fun(t1, [y0 + z1])[0]
            F2 = fun(t2, [y0 + z2])[0]
            nfev += 3
            if not (isfinite(F0) and isfinite(F1) and isfinite(F2)):
                break
            f_r = F0 * tr0 + F1 * tr1 + F2 * tr2 - m_r * w0
            f_c = F0 * tc0 + F1 * tc1 + F2 * tc2 - m_c * complex(w1, w2)
            if not (isfinite(f_r) and cmath.isfinite(f_c)):
                raise ValueError("array must not contain infs or NaNs")
            d_r = f_r / a_r
            d_c = f_c / a_c
            d1, d2 = d_c.real, d_c.imag
            v0, v1, v2 = d_r * inv_scale, d1 * inv_scale, d2 * inv_scale
            dW_norm = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) / root_size
            if dW_norm_old is not None:
                rate = dW_norm / dW_norm_old
            if rate is not None and (
                rate >= 1 or rate ** (_NEWTON_MAXITER - k) / (1 - rate) * dW_norm > tol
            ):
                break
            w0, w1, w2 = w0 + d_r, w1 + d1, w2 + d2
            z0 = T0[0] * w0 + T0[1] * w1 + T0[2] * w2
            z1 = T1[0] * w0 + T1[1] * w1 + T1[2] * w2
            z2 = T2[0] * w0 + T2[1] * w1 + T2[2] * w2
            if dW_norm == 0 or (rate is not None and rate / (1 - rate) * dW_norm < tol):
                converged = True
                break
            dW_norm_old = dW_norm
        self.nfev += nfev
        return converged, k + 1, [[z0], [z1], [z2]], rate

    def _collocation(self, t, y, h, Z0, scale, tol, lu_r, lu_c):
        # scipy.integrate._ivp.radau.solve_collocation_system, element by element: the three
        # stages written out, the n components in lists
        n = self.n
        if n == 1 and self._scalar_path:
            return self._collocation1(t, y, h, Z0, scale, tol, lu_r, lu_c)
        if n > 1 and self._generated_path and n <= _GENERATED_MAX:
            out = _collocation_function(n)(self._lf, t, y, h, Z0, scale, tol, lu_r, lu_c)
            self.nfev += out[4]
            return out[:4]
        fun = self._lf
        m_r, m_c = _MU_REAL / h, _MU_COMPLEX / h
        (T00, T01, T02), (T10, T11, T12), (T20, T21, T22) = _T
        (I00, I01, I02), (I10, I11, I12), (I20, I21, I22) = _TI
        tr0, tr1, tr2 = _TI_REAL
        tc0, tc1, tc2 = _TI_COMPLEX
        rn = range(n)
        z0, z1, z2 = Z0
        w0 = [I00 * z0[j] + I01 * z1[j] + I02 * z2[j] for j in rn]
        w1 = [I10 * z0[j] + I11 * z1[j] + I12 * z2[j] for j in rn]
        w2 = [I20 * z0[j] + I21 * z1[j] + I22 * z2[j] for j in rn]
        t0, t1, t2 = t + h * _C[0], t + h * _C[1], t + h * _C[2]
        inv_scale = [1.0 / s for s in scale]
        root_size = math.sqrt(3 * n)
        isfinite = math.isfinite
        dW_norm_old = None
        converged = False
        rate = None
        nfev = 0
        k = 0
        for k in range(_NEWTON_MAXITER):
            F0 = fun(t0, [a + b for a, b in zip(y, z0, strict=True)])
            F1 = fun(t1, [a + b for a, b in zip(y, z1, strict=True)])
            F2 = fun(t2, [a + b for a, b in zip(y, z2, strict=True)])
            nfev += 3
            if not all([isfinite(v) for v in F0 + F1 + F2]):
                break
            f_r = [F0[j] * tr0 + F1[j] * tr1 + F2[j] * tr2 - m_r * w0[j] for j in rn]
            f_c = [F0[j] * tc0 + F1[j] * tc1 + F2[j] * tc2 - m_c * complex(w1[j], w2[j])
                   for j in rn]  # fmt: skip
            d_r = _lu_solve(lu_r, f_r)
            d_c = _lu_solve(lu_c, f_c)
            d1 = [v.real for v in d_c]
            d2 = [v.imag for v in d_c]
            ss = 0.0
            for row in (d_r, d1, d2):
                for v, q in zip(row, inv_scale, strict=True):
                    v *= q
                    ss += v * v
            dW_norm = math.sqrt(ss) / root_size
            if dW_norm_old is not None:
                rate = dW_norm / dW_norm_old
            if rate is not None and (
                rate >= 1 or rate ** (_NEWTON_MAXITER - k) / (1 - rate) * dW_norm > tol
            ):
                break
            w0 = [a + b for a, b in zip(w0, d_r, strict=True)]
            w1 = [a + b for a, b in zip(w1, d1, strict=True)]
            w2 = [a + b for a, b in zip(w2, d2, strict=True)]
            z0 = [T00 * w0[j] + T01 * w1[j] + T02 * w2[j] for j in rn]
            z1 = [T10 * w0[j] + T11 * w1[j] + T12 * w2[j] for j in rn]
            z2 = [T20 * w0[j] + T21 * w1[j] + T22 * w2[j] for j in rn]
            if dW_norm == 0 or (rate is not None and rate / (1 - rate) * dW_norm < tol):
                converged = True
                break
            dW_norm_old = dW_norm
        self.nfev += nfev
        return converged, k + 1, [z0, z1, z2], rate

    def _rms(self, v: list, scale: list) -> float:
        ss = 0.0
        for a, s in zip(v, scale, strict=True):
            q = a / s
            ss += q * q
        return math.sqrt(ss) / math.sqrt(len(v))

    # -- one step: scipy's Radau._step_impl -------------------------------------------------
    def _step_impl(self):
        if self.n == 1 and self._scalar_path:
            return self._step_impl1()
        t = self.t
        y = self._yl
        f = self._fl
        n = self.n
        direction = self._dir
        max_step = self.max_step
        atol = self._atol_l
        rtol = self.rtol

        min_step = 10 * abs(math.nextafter(t, direction * math.inf) - t)
        if self.h_abs > max_step:
            h_abs, h_abs_old, error_norm_old = max_step, None, None
        elif self.h_abs < min_step:
            h_abs, h_abs_old, error_norm_old = min_step, None, None
        else:
            h_abs, h_abs_old, error_norm_old = self.h_abs, self.h_abs_old, self.error_norm_old

        lu_r, lu_c = self._lu_r, self._lu_c
        current_jac = self.current_jac
        jac = self.jac
        generated = n > 1 and self._generated_path and n <= _GENERATED_MAX
        parts = _step_parts(n) if generated else None

        rejected = False
        step_accepted = False
        while not step_accepted:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            h = h_abs * direction
            t_new = t + h
            if direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound
            h = t_new - t
            h_abs = abs(h)

            if self._Q is None:
                Z0 = [[0.0] * n for _ in range(3)]
            elif parts is not None:
                Z0 = parts[0](self._Q, self._yold_l, y, t, h, self.t_old, self.t - self.t_old)
            else:  # the last step's collocation polynomial, extrapolated
                Q, yo, t0, h0 = self._Q, self._yold_l, self.t_old, self.t - self.t_old
                Z0 = []
                for c in _C:
                    x = (t + h * c - t0) / h0
                    x2 = x * x
                    x3 = x2 * x
                    Z0.append([Q[j][0] * x + Q[j][1] * x2 + Q[j][2] * x3 + yo[j] - y[j]
                               for j in range(n)])  # fmt: skip

            scale = [atol[j] + abs(y[j]) * rtol for j in range(n)]

            converged = False
            while not converged:
                if lu_r is None or lu_c is None:
                    lu_r, lu_c = self._factor(h)
                converged, n_iter, Z, rate = self._collocation(
                    t, y, h, Z0, scale, self.newton_tol, lu_r, lu_c
                )
                if not converged:
                    if current_jac:
                        break
                    self._jacobian(t, y, f)
                    current_jac = True
                    lu_r = lu_c = None

            if not converged:
                h_abs *= 0.5
                lu_r = lu_c = None
                continue

            Z0r, Z1r, Z2r = Z
            if parts is not None:
                y_new, ZE, error, scale, error_norm = parts[1](lu_r, y, f, Z, h, atol, rtol)
            else:
                y_new = [y[j] + Z2r[j] for j in range(n)]
                ZE = [(Z0r[j] * _E[0] + Z1r[j] * _E[1] + Z2r[j] * _E[2]) / h for j in range(n)]
                error = _lu_solve(lu_r, [f[j] + ZE[j] for j in range(n)])
                scale = [atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol for j in range(n)]
                error_norm = self._rms(error, scale)
            safety = 0.9 * (2 * _NEWTON_MAXITER + 1) / (2 * _NEWTON_MAXITER + n_iter)

            if rejected and error_norm > 1:
                self.nfev += 1
                fe = self._lf(t, [y[j] + error[j] for j in range(n)])
                error = _lu_solve(lu_r, [fe[j] + ZE[j] for j in range(n)])
                error_norm = self._rms(error, scale)

            if error_norm > 1:
                factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
                h_abs *= max(_MIN_FACTOR, safety * factor)
                lu_r = lu_c = None
                rejected = True
            else:
                step_accepted = True

        recompute_jac = jac is not None and n_iter > 2 and rate > 1e-3

        factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
        factor = min(_MAX_FACTOR, safety * factor)

        if not recompute_jac and factor < 1.2:
            factor = 1
        else:
            lu_r = lu_c = None

        self.nfev += 1
        f_new = list(self._lf(t_new, y_new))
        if recompute_jac:
            self._jacobian(t_new, y_new, f_new)
            current_jac = True
        elif jac is not None:
            current_jac = False

        self.h_abs_old = self.h_abs
        self.error_norm_old = error_norm
        self.h_abs = h_abs * factor

        self._yold_l = y
        self.t = t_new
        self._yl = y_new
        self._fl = f_new
        self.y = np.array(y_new)
        if parts is not None:
            self._Q = parts[2](Z)
        else:
            self._Q = [[Z0r[j] * _P[0][k] + Z1r[j] * _P[1][k] + Z2r[j] * _P[2][k]
                        for k in range(3)] for j in range(n)]  # fmt: skip
        self._lu_r, self._lu_c = lu_r, lu_c
        self.current_jac = current_jac
        self.t_old = t
        return True, None

    def _step_impl1(self):
        # _step_impl for one state: the same operations on scalars (the 1 x 1 LU solve is a
        # division by its pivot, after the same finiteness check)
        t = self.t
        y = self._yl[0]
        f = self._fl[0]
        direction = self._dir
        max_step = self.max_step
        atol = self._atol_l[0]
        rtol = self.rtol
        isfinite = math.isfinite

        min_step = 10 * abs(math.nextafter(t, direction * math.inf) - t)
        if self.h_abs > max_step:
            h_abs, h_abs_old, error_norm_old = max_step, None, None
        elif self.h_abs < min_step:
            h_abs, h_abs_old, error_norm_old = min_step, None, None
        else:
            h_abs, h_abs_old, error_norm_old = self.h_abs, self.h_abs_old, self.error_norm_old

        lu_r, lu_c = self._lu_r, self._lu_c
        current_jac = self.current_jac
        jac = self.jac
        E0, E1, E2 = _E

        rejected = False
        step_accepted = False
        while not step_accepted:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            h = h_abs * direction
            t_new = t + h
            if direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound
            h = t_new - t
            h_abs = abs(h)

            if self._Q is None:
                Z0 = [[0.0], [0.0], [0.0]]
            else:  # the last step's collocation polynomial, extrapolated
                ((q0, q1, q2),) = self._Q
                yo, t0, h0 = self._yold_l[0], self.t_old, self.t - self.t_old
                Z0 = []
                for c in _C:
                    x = (t + h * c - t0) / h0
                    x2 = x * x
                    x3 = x2 * x
                    Z0.append([q0 * x + q1 * x2 + q2 * x3 + yo - y])

            scale = atol + abs(y) * rtol

            converged = False
            while not converged:
                if lu_r is None or lu_c is None:
                    lu_r, lu_c = self._factor(h)
                converged, n_iter, Z, rate = self._collocation1(
                    t, [y], h, Z0, [scale], self.newton_tol, lu_r, lu_c
                )
                if not converged:
                    if current_jac:
                        break
                    self._jacobian(t, [y], [f])
                    current_jac = True
                    lu_r = lu_c = None

            if not converged:
                h_abs *= 0.5
                lu_r = lu_c = None
                continue

            z0, z1, z2 = Z[0][0], Z[1][0], Z[2][0]
            y_new = y + z2
            ZE = (z0 * E0 + z1 * E1 + z2 * E2) / h
            pivot = lu_r[0][0][0]
            b = f + ZE
            if not isfinite(b):
                raise ValueError("array must not contain infs or NaNs")
            error = b / pivot
            scale = atol + max(abs(y), abs(y_new)) * rtol
            q = error / scale
            error_norm = math.sqrt(0.0 + q * q) / math.sqrt(1)
            safety = 0.9 * (2 * _NEWTON_MAXITER + 1) / (2 * _NEWTON_MAXITER + n_iter)

            if rejected and error_norm > 1:
                self.nfev += 1
                fe = self._lf(t, [y + error])
                b = fe[0] + ZE
                if not isfinite(b):
                    raise ValueError("array must not contain infs or NaNs")
                error = b / pivot
                q = error / scale
                error_norm = math.sqrt(0.0 + q * q) / math.sqrt(1)

            if error_norm > 1:
                factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
                h_abs *= max(_MIN_FACTOR, safety * factor)
                lu_r = lu_c = None
                rejected = True
            else:
                step_accepted = True

        recompute_jac = jac is not None and n_iter > 2 and rate > 1e-3

        factor = _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
        factor = min(_MAX_FACTOR, safety * factor)

        if not recompute_jac and factor < 1.2:
            factor = 1
        else:
            lu_r = lu_c = None

        self.nfev += 1
        f_new = list(self._lf(t_new, [y_new]))
        if recompute_jac:
            self._jacobian(t_new, [y_new], f_new)
            current_jac = True
        elif jac is not None:
            current_jac = False

        self.h_abs_old = self.h_abs
        self.error_norm_old = error_norm
        self.h_abs = h_abs * factor

        self._yold_l = self._yl
        self.t = t_new
        self._yl = [y_new]
        self._fl = f_new
        self.y = np.array([y_new])
        (P00, P01, P02), (P10, P11, P12), (P20, P21, P22) = _P
        self._Q = [[z0 * P00 + z1 * P10 + z2 * P20, z0 * P01 + z1 * P11 + z2 * P21,
                    z0 * P02 + z1 * P12 + z2 * P22]]  # fmt: skip
        self._lu_r, self._lu_c = lu_r, lu_c
        self.current_jac = current_jac
        self.t_old = t
        return True, None

    def _dense_output_impl(self):
        return RadauDenseOutput(self.t_old, self.t, np.array(self._yold_l), np.array(self._Q))
