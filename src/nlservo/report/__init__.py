"""Reporting for the book: the table renderer, the verdict scale and the claims registry.

``html_table`` is the one table renderer every chapter uses. ``Verdict`` is the book's one
verdict scale; ``compare``, ``judge_checks`` and ``combine`` are the only ways a verdict is
derived, so no chapter types one. ``record_claim`` fills the claims registry that the
"Claims and verdicts" page renders.
"""

from ._claims import ClaimResult, claims_dir, load_claim_results, plain_quote, record_claim
from ._table import Code, Link, html_table
from ._verdict import Comparison, Verdict, combine, compare, judge_checks

__all__ = [
    "ClaimResult",
    "Code",
    "Comparison",
    "Link",
    "Verdict",
    "claims_dir",
    "combine",
    "compare",
    "html_table",
    "judge_checks",
    "load_claim_results",
    "plain_quote",
    "record_claim",
]
