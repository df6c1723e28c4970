"""scipy's Radau IIA solver with its dense LU factorisations and solves sent straight to LAPACK.

``scipy.integrate.Radau`` factors and solves its small Newton systems through
``scipy.linalg.lu_factor`` and ``lu_solve``; for the 1- to 4-state circuit models of this
package their argument handling (batch dispatch, ``asarray_chkfinite``, the LAPACK look-up)
costs more than the factorisation itself. :class:`LapackRadau` makes the same ``getrf`` and
``getrs`` calls, with the same arguments, so every step, and hence the solution, is bit for bit
scipy's ``method="Radau"``; only the per-call overhead goes.
"""

from __future__ import annotations

from warnings import warn

import numpy as np
from scipy.integrate import Radau
from scipy.linalg import LinAlgWarning
from scipy.linalg.lapack import dgetrf, dgetrs, zgetrf, zgetrs
from scipy.sparse import issparse

__all__ = ["LapackRadau"]


def _check_finite(a: np.ndarray) -> None:
    # what lu_factor / lu_solve's check_finite=True does: refuse infs and NaNs
    if not np.isfinite(a).all():
        raise ValueError("array must not contain infs or NaNs")


class LapackRadau(Radau):
    """``scipy.integrate.Radau`` (pass it as ``solve_ivp(method=LapackRadau)``), dense LU via
    LAPACK ``?getrf`` / ``?getrs`` directly: the same results, less Python overhead."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if issparse(self.J):  # sparse Jacobians keep scipy's splu route
            return

        def lu(A):
            self.nlu += 1
            _check_finite(A)
            getrf = zgetrf if np.iscomplexobj(A) else dgetrf
            lu_, piv, info = getrf(A, overwrite_a=True)
            if info < 0:
                raise ValueError(f"illegal value in {-info}th argument of internal getrf")
            if info > 0:
                warn(
                    f"Diagonal number {info} is exactly zero. Singular matrix.",
                    LinAlgWarning,
                    stacklevel=2,
                )
            return lu_, piv

        def solve_lu(LU, b):
            _check_finite(b)
            lu_, piv = LU
            getrs = zgetrs if (np.iscomplexobj(lu_) or np.iscomplexobj(b)) else dgetrs
            x, info = getrs(lu_, piv, b, trans=0, overwrite_b=True)
            if info != 0:
                raise ValueError(f"illegal value in {-info}th argument of internal getrs")
            return x

        self.lu = lu
        self.solve_lu = solve_lu
