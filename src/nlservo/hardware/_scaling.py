"""Magnitude and time scaling of a normalised model onto the analog computer.

Both theses had to map their normalised equations onto a +-100 V (or +-50 V) machine: every
variable ``x_i`` becomes a voltage ``X_i = s_i x_i`` with ``s_i = V / x_i,max`` (so the largest
expected excursion uses the full range), and problem time ``t`` becomes computer time
``tau = beta t``. An integrator of time constant RC then receives the coefficients
``c_ij = RC (s_i / s_j) a_ij / beta``, each set as a potentiometer ``p in [0, 1]`` times an
amplifier input gain ``g`` (1 or 10 on the machines of the period).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .._validate import positive

__all__ = ["ScaledPatch", "scale_patch"]


@dataclass(frozen=True)
class ScaledPatch:
    """A state-space model scaled onto the machine: the patch-board settings.

    Attributes
    ----------
    time_scale : float
        Computer seconds per problem time unit (``beta``).
    state_scale : ndarray
        Volts per problem unit for each state (``s_i``).
    input_scale, output_scale : float
        Volts per problem unit of the input and the output.
    coefficients : ndarray
        ``[A_c | B_c]`` in computer time and volts: the gain from each source into each
        integrator.
    potentiometers : ndarray
        Potentiometer settings in [0, 1], same shape as ``coefficients``.
    input_gains : ndarray
        Integrator input gains (from ``gains``), same shape; 0 where no connection.
    signs : ndarray
        Sign of each coefficient (+1, -1, 0): where an inverter is needed.
    output_row : ndarray
        ``C_c`` (volts out per volt of each integrator).
    machine_volts : float
        Reference voltage of the machine.
    integrator_rc : float
        RC of the integrators' unit input, seconds: a setting ``p g`` integrates at
        ``p g / RC`` per computer second.
    """

    time_scale: float
    state_scale: np.ndarray
    input_scale: float
    output_scale: float
    coefficients: np.ndarray
    potentiometers: np.ndarray
    input_gains: np.ndarray
    signs: np.ndarray
    output_row: np.ndarray
    machine_volts: float
    integrator_rc: float = 1.0

    def statespace(self) -> control.StateSpace:
        """The machine's equations in computer time and volts (reassembled from the settings)."""
        n = self.state_scale.size
        realised = self.signs * self.potentiometers * self.input_gains / self.integrator_rc
        A = realised[:, :n]
        B = realised[:, n:]
        return control.ss(A, B, self.output_row.reshape(1, -1), np.zeros((1, 1)))

    def to_problem(self) -> control.StateSpace:
        """Undo the scaling: the problem-time model that this patch computes."""
        S = np.diag(self.state_scale)
        Si = np.diag(1.0 / self.state_scale)
        m = self.statespace()
        A = Si @ np.asarray(m.A) @ S * self.time_scale
        B = Si @ np.asarray(m.B) * self.input_scale * self.time_scale
        C = np.asarray(m.C) @ S / self.output_scale
        return control.ss(A, B, C, np.zeros((1, 1)))


def scale_patch(
    plant: control.StateSpace | control.TransferFunction,
    x_max: np.ndarray | list[float],
    u_max: float,
    y_max: float | None = None,
    time_scale: float = 1.0,
    machine_volts: float = 100.0,
    gains: tuple[float, ...] = (1.0, 10.0),
    integrator_rc: float = 1.0,
) -> ScaledPatch:
    """Scale a normalised SISO model onto the machine and return the patch settings.

    Parameters
    ----------
    plant : control.StateSpace or control.TransferFunction
        The normalised model (a transfer function is realised with ``control.ss``).
    x_max : array_like
        Largest expected magnitude of each state (each > 0).
    u_max : float
        Largest expected input magnitude (> 0).
    y_max : float, optional
        Largest expected output magnitude (> 0); default from ``C x_max``.
    time_scale : float
        Computer seconds per problem time unit (> 0); > 1 slows the problem down.
    machine_volts : float
        Reference voltage of the machine (> 0), 100 V for the K2-XA machine, 50 V for K2-W.
    gains : tuple of float
        Available integrator input gains (each > 0).
    integrator_rc : float
        RC of the integrators' unit input in seconds (> 0); Ito's fast machine used small RC.

    Returns
    -------
    ScaledPatch

    Raises
    ------
    ValueError
        On bad arguments, or when a coefficient exceeds the largest gain (change
        ``time_scale`` or the magnitude scales).

    References
    ----------
    Hopkins 1964, Section II.B, Fig. 7; Ito 1965, Section 3.6, Fig. 51.

    Examples
    --------
    Hopkins' servo (zeta = 0.8), errors up to 1 unit, on a 100 V machine, slowed 10x:

    >>> G = control.ss([[0.0, 1.0], [0.0, -1.6]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    >>> patch = scale_patch(G, x_max=[1.0, 0.5], u_max=0.5, time_scale=10.0)
    >>> patch.potentiometers.round(3).tolist()
    [[0.0, 0.05, 0.0], [0.0, 0.16, 0.1]]
    """
    if isinstance(plant, control.TransferFunction):
        plant = control.ss(plant)
    if plant.ninputs != 1 or plant.noutputs != 1:
        raise ValueError("plant must be SISO")
    A = np.asarray(plant.A, dtype=float)
    B = np.asarray(plant.B, dtype=float)
    C = np.asarray(plant.C, dtype=float)
    n = A.shape[0]
    x_max = np.asarray(x_max, dtype=float).reshape(-1)
    if x_max.size != n:
        raise ValueError(f"x_max must hold {n} values (one per state), got {x_max.size}")
    if np.any(~(x_max > 0)) or np.any(~np.isfinite(x_max)):
        raise ValueError("x_max must hold finite values > 0")
    u_max = positive("u_max", u_max)
    beta = positive("time_scale", time_scale)
    V = positive("machine_volts", machine_volts)
    gains_arr = np.sort(np.asarray(gains, dtype=float))
    if gains_arr.size == 0 or np.any(~(gains_arr > 0)):
        raise ValueError("gains must hold values > 0")
    if y_max is None:
        y_max = float(np.sum(np.abs(C) * x_max))
    y_max = positive("y_max", y_max)
    s = V / x_max
    su = V / u_max
    sy = V / y_max
    rc = positive("integrator_rc", integrator_rc)
    coef = rc * np.hstack([(s[:, None] / s[None, :]) * A / beta, (s[:, None] / su) * B / beta])
    pots = np.zeros_like(coef)
    gmat = np.zeros_like(coef)
    for idx, c in np.ndenumerate(coef):
        mag = abs(c)
        if mag == 0.0:
            continue
        fit = gains_arr[gains_arr >= mag * (1 - 1e-12)]
        if fit.size == 0:
            raise ValueError(
                f"coefficient {idx} = {c:.6g} exceeds the largest gain {gains_arr[-1]:g}; "
                "increase time_scale or change the magnitude scales"
            )
        gmat[idx] = fit[0]
        pots[idx] = mag / fit[0]
    return ScaledPatch(
        time_scale=beta,
        state_scale=s,
        input_scale=su,
        output_scale=sy,
        coefficients=coef,
        potentiometers=pots,
        input_gains=gmat,
        signs=np.sign(coef),
        output_row=(C / s[None, :] * sy).reshape(-1),
        machine_volts=V,
        integrator_rc=rc,
    )
