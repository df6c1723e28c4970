"""Plants and closed forms written by hand for the tests (independent of the library's own).

Importable from every test module (``pythonpath = ["tests"]`` in ``pyproject.toml``).
"""

from __future__ import annotations

import control


def hopkins(zeta: float) -> control.TransferFunction:
    """Hopkins' normalised servo ``1 / (s (s + 2 zeta))``, typed in (not ``hopkins_plant``)."""
    return control.tf([1], [1, 2 * zeta, 0])
