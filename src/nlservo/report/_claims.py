"""The claims registry: chapters record each thesis claim's verdict; one page lists them all.

The claims themselves (key, thesis, location, the sentence quoted) are data, in
``data/claims.csv``. A chapter computes its comparison and calls :func:`record_claim`; when the
environment variable ``NLSERVO_CLAIMS_DIR`` names a folder (the book build sets it), the result is
written there as ``<key>.json``, and the "Claims and verdicts" page reads them back with
:func:`load_claim_results`.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import asdict, dataclass
from pathlib import Path

from ._verdict import Comparison, Verdict

__all__ = ["ClaimResult", "claims_dir", "load_claim_results", "plain_quote", "record_claim"]

ENV_VAR = "NLSERVO_CLAIMS_DIR"


@dataclass(frozen=True)
class ClaimResult:
    """A checked claim: its verdict and the numbers behind it, as the book shows them.

    ``thesis_value``, ``recomputed``, ``tolerance`` and ``deviation`` are display strings
    (formatted once, where the comparison was made); ``section`` is the chapter's document name
    and anchor (``"hopkins3_quasi_optimal#claim-4"``) where the claim is discussed;
    ``knife_edge`` is empty unless the verdict turns on a knife edge, and then says what lies on
    each side.
    """

    key: str
    verdict: Verdict
    thesis_value: str
    recomputed: str
    tolerance: str
    deviation: str
    section: str
    note: str = ""
    knife_edge: str = ""


_TEX_GLYPHS = {
    "\\nabla": "∇",
    "^2": "²",
    "_{eq}": "_eq",
    "\\pm": "±",
    "\\zeta": "ζ",
    "\\sigma": "σ",
    "\\delta": "δ",
    "\\lambda": "λ",
    "\\beta": "β",
}


def plain_quote(text: str) -> str:
    r"""A quoted thesis sentence for display: the OCR's inline TeX shown as plain text.

    ``data/claims.csv`` keeps each sentence as the OCR prints it, inline ``$...$`` included
    (often garbled: the OCR's ``\nabla`` is usually Hopkins' sigma). Shown as prose or in a
    table, that TeX would either be typeset wrongly or appear raw; this keeps the OCR's glyphs
    and drops the markup.

    Examples
    --------
    >>> plain_quote("vertical lines at  $\\nabla = 0.707$ .")
    'vertical lines at ∇ = 0.707.'
    """

    def untex(m: re.Match) -> str:
        t = m.group(1).strip()
        for tex, glyph in _TEX_GLYPHS.items():
            t = t.replace(tex, glyph)
        return t.replace("{", "").replace("}", "").replace("\\", "")

    if "$$" in text:
        raise ValueError(
            "text holds a display equation: show it as code (nlservo.report.Code), not as prose"
        )
    out = re.sub(r"\s+", " ", re.sub(r"\$([^$]*)\$", untex, text))
    return out.replace(" .", ".").replace(" ,", ",").strip()


def claims_dir() -> Path | None:
    """The folder the registry writes to (``$NLSERVO_CLAIMS_DIR``), or None when unset."""
    d = os.environ.get(ENV_VAR, "")
    return Path(d) if d else None


def _known_keys() -> set[str]:
    from .. import data  # the registry checks keys against data/claims.csv

    return {r["key"] for r in data.load_claims().rows()}


def _fmt(x: float, fmt: str) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def _values(a, fmt: str) -> str:
    return ", ".join(format(float(v), fmt) for v in a) if a.size <= 4 else f"{a.size} values"


def record_claim(
    key: str,
    verdict: Verdict | Comparison,
    *,
    section: str,
    thesis_value: str | None = None,
    recomputed: str | None = None,
    tolerance: str | None = None,
    deviation: str | None = None,
    fmt: str = ".4g",
    note: str = "",
    knife_edge: str = "",
) -> ClaimResult:
    """Record the verdict on one claim of ``data/claims.csv``.

    Parameters
    ----------
    key : str
        The claim's key in ``data/claims.csv``.
    verdict : Verdict or Comparison
        The derived verdict, or the comparison it is derived from (its numbers then fill the
        display fields that are not given).
    section : str
        Document name and anchor of the chapter section that discusses the claim.
    thesis_value, recomputed, tolerance, deviation : str, optional
        Display strings; required when ``verdict`` is a bare :class:`Verdict` of a quantitative
        claim (pass ``""`` for a qualitative one).
    fmt : str
        Format for the numbers taken from a :class:`Comparison`.
    note, knife_edge : str
        A short remark; for a knife-edge verdict, what lies on each side.

    Returns
    -------
    ClaimResult
        Also written to ``$NLSERVO_CLAIMS_DIR/<key>.json`` when that variable is set.

    Raises
    ------
    ValueError
        If ``key`` is not in ``data/claims.csv``, ``section`` is empty, or a display field is
        missing for a bare verdict.

    Examples
    --------
    >>> from nlservo.report import compare
    >>> r = record_claim("h64.IIA.dropout", compare(0.14, 0.1494, 0.01), section="hopkins2a_phase_plane#dropout")
    >>> r.verdict, r.deviation
    (<Verdict.CONFIRMED: 'confirmed'>, '0.0094')
    """
    if key not in _known_keys():
        raise ValueError(f"key must be a claim key of data/claims.csv, got {key!r}")
    if not section:
        raise ValueError("section must name the chapter section (docname#anchor)")
    fields = {
        "thesis_value": thesis_value,
        "recomputed": recomputed,
        "tolerance": tolerance,
        "deviation": deviation,
    }
    if isinstance(verdict, Comparison):
        c = verdict
        derived = {
            "thesis_value": _values(c.thesis, fmt),
            "recomputed": _values(c.recomputed, fmt),
            "tolerance": ("rel. " if c.relative else "") + _fmt(c.tolerance, fmt),
            "deviation": _fmt(c.deviation, fmt),
        }
        fields = {k: derived[k] if v is None else v for k, v in fields.items()}
        v = c.verdict
    else:
        v = Verdict(verdict)
        missing = [k for k, val in fields.items() if val is None]
        if missing:
            raise ValueError(f"{missing} must be given with a bare verdict ('' if qualitative)")
    result = ClaimResult(key, v, section=section, note=note, knife_edge=knife_edge, **fields)
    d = claims_dir()
    if d is not None:
        d.mkdir(parents=True, exist_ok=True)
        payload = asdict(result) | {"verdict": v.value}
        (d / f"{key}.json").write_text(json.dumps(payload, indent=1), encoding="utf-8")
    return result


def load_claim_results(directory: str | os.PathLike | None = None) -> dict[str, ClaimResult]:
    """Read back every recorded claim (default folder: ``$NLSERVO_CLAIMS_DIR``), by key.

    Raises
    ------
    ValueError
        If no folder is given or set, or a file is not a recorded claim.
    """
    d = Path(directory) if directory is not None else claims_dir()
    if d is None:
        raise ValueError(f"directory must be given, or {ENV_VAR} set")
    out: dict[str, ClaimResult] = {}
    for p in sorted(d.glob("*.json")):
        raw = json.loads(p.read_text(encoding="utf-8"))
        try:
            raw["verdict"] = Verdict(raw["verdict"])
            out[raw["key"]] = ClaimResult(**raw)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{p} is not a recorded claim: {exc}") from exc
    return out
