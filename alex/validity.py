"""Validity ranges: the low-level context description of a Context agent (paper 3.3.2 and 3.3.6)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ValidityRange:
    """A read-only view of one signal's range in one Context agent.

    The range is *valid* for an observation ``o`` iff ``lo <= o <= hi`` and *validable* iff
    ``validable_lo <= o <= validable_hi``, where the validable range is the validity range widened by
    each bound's next tracker step (``validable_lo = lo - delta_lo``). A validable agent may propose its
    action and, when the tutor confirms it, grows to include ``o``.

    >>> r = ValidityRange(lo=0.0, hi=1.0, validable_lo=-0.5, validable_hi=1.25)
    >>> r.is_valid(1.1), r.is_validable(1.1)
    (False, True)
    """

    lo: float
    hi: float
    validable_lo: float
    validable_hi: float

    def is_valid(self, o: float) -> bool:
        """Whether ``o`` lies in the validity range."""
        return self.lo <= o <= self.hi

    def is_validable(self, o: float) -> bool:
        """Whether ``o`` lies in the validable (widened) range."""
        return self.validable_lo <= o <= self.validable_hi

    @property
    def width(self) -> float:
        """``hi - lo``."""
        return self.hi - self.lo

    def to_dict(self) -> dict[str, float]:
        """The four bounds as a JSON-ready dict."""
        return {"lo": self.lo, "hi": self.hi, "validable_lo": self.validable_lo, "validable_hi": self.validable_hi}
