"""The claims table: what the paper says, what the emulator computes, and whether they agree."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["Claim", "STATUSES"]

STATUSES = ("reproduced", "differs", "not-testable")
"""``reproduced``: the emulator's figure agrees with the paper's within the stated
tolerance; ``differs``: it does not, and ``note`` says why (computed, not asserted);
``not-testable``: the emulator cannot decide it (``note`` says what is missing)."""


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and the emulator's verdict on it.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``"budget-points"``.
    claim : str
        The claim in a sentence, with the paper's section.
    paper : str
        The paper's figure, quoted.
    emulator : str
        The emulator's figure, computed by this run.
    status : str
        One of :data:`STATUSES`.
    note : str
        How the figure was obtained; for ``differs``, the computed reason.
    section : str
        Where in the paper.
    data : dict
        Machine-readable numbers behind ``emulator`` (for results.json and tests).
    figures : tuple of str
        File names (in the output folder) of the figures that show this claim.
    """

    id: str
    claim: str
    paper: str
    emulator: str
    status: str
    note: str
    section: str = ""
    data: dict[str, Any] = field(default_factory=dict)
    figures: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    def to_json(self) -> dict[str, Any]:
        """JSON form (results.json)."""
        d = asdict(self)
        d["figures"] = list(self.figures)
        return d
