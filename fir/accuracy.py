"""Streaming per-marker accuracy of FIR results against the truth.

The error of a found marker is the Euclidean distance between the reported
centre and the true centre in (field line, pixel) units:
``sqrt((row - true_row)**2 + (col - true_col)**2)``, a field line and a pixel
counting as one unit each even though on the picture a field line is 1.125
times as tall as a pixel is wide (:data:`fir.lattice.FIELD_ASPECT`, twice the
frame's 0.5625 pixels per frame line).  A marker that is visible in the truth but
not reported lowers its found rate; a marker absent from the truth (``None``)
does not count towards the found rate (a report of it is counted as a false
find).  Nothing is kept per field except the first 100 failed fields.

A field *fails* for one reason, the first of :data:`REASONS` that applies
(:func:`field_reason`): the program's own failure (a field that never
arrived, the deadline, the race, a bus timeout, a bus error), else a marker of the
truth that was hidden and not found, a visible marker not found, or a
marker reported in another's place (or while hidden).  Failed fields are
counted by reason.
"""

from __future__ import annotations

import math

__all__ = ["MarkerAccuracy", "REASONS", "field_reason", "is_wrong", "failure_kind"]

_MAX_FAILED = 100

REASONS: tuple[str, ...] = ("stale field", "deadline", "race", "bus timeout", "bus error",
                            "marker hidden", "marker missed", "marker wrong")
"""Why a field failed, in order of precedence (see :func:`field_reason`)."""


def failure_kind(failed: str) -> str:
    """The reason (one of the first five :data:`REASONS`) of a program's ``failed`` text.

    ``"stale field: ..."`` (a field that never arrived), ``"deadline"``, ``"race: ..."``
    (a read of a row the next field had overwritten),
    ``"bus error: bus timeout ..."`` (an access the bus timer ended) and any
    other bus error; an unknown text is returned as it is.
    """
    text = str(failed)
    if text.startswith("stale field"):
        return "stale field"
    if text.startswith("deadline"):
        return "deadline"
    if text.startswith("race"):
        return "race"
    if text.startswith("bus error"):
        return "bus timeout" if "bus timeout" in text else "bus error"
    return text


def is_wrong(got, name: str, truth: dict) -> bool:
    """Whether a find ``got`` of marker ``name`` lies nearer another visible marker's
    true centre than its own (or its own is not visible)."""
    own = truth.get(name)
    if own is None:
        return True
    e = math.hypot(got[0] - own[0], got[1] - own[1])
    return any(other != name and q is not None and math.hypot(got[0] - q[0], got[1] - q[1]) < e
               for other, q in truth.items())


def field_reason(truth: dict, result: dict) -> str | None:
    """Why a field failed, or None when every marker of ``truth`` was found right.

    Parameters
    ----------
    truth : dict
        ``{marker: [row, col] or None}`` (None = hidden), the markers judged.
    result : dict
        A :class:`fir.program.FirProgram` result (``centres``, ``failed``).

    Returns
    -------
    str or None
        The first of :data:`REASONS` that holds: the program's ``failed``
        (:func:`failure_kind`), ``"marker hidden"`` (a marker hidden and not
        reported), ``"marker missed"`` (visible, not found), ``"marker
        wrong"`` (:func:`is_wrong`, or reported while hidden).
    """
    failed = result.get("failed")
    if failed:
        return failure_kind(failed)
    centres = result.get("centres") or {}
    hidden = missed = wrong = False
    for name, t in truth.items():
        got = centres.get(name)
        if got is None:
            if t is None:
                hidden = True
            else:
                missed = True
        elif is_wrong(got, name, truth):
            wrong = True
    if hidden:
        return "marker hidden"
    if missed:
        return "marker missed"
    if wrong:
        return "marker wrong"
    return None


class _Stat:
    __slots__ = ("expected", "found", "sq", "max", "false", "wrong")

    def __init__(self) -> None:
        self.expected = 0
        self.found = 0
        self.wrong = 0
        self.sq = 0.0
        self.max = 0.0
        self.false = 0


class MarkerAccuracy:
    """Accumulate, field by field, how often and how well each marker was found.

    A find is counted ``wrong`` when it lies nearer another visible marker's true centre than its
    own (another marker found in its place, e.g. the heel taken for the malleolus);
    ``correct_rate`` is the share of visible fields in which the marker was found and not wrong.
    A find that is merely off (a blurred streak's centre) is not wrong; its error says how far.
    A field with a reason (:func:`field_reason`) is a failed field, counted by its reason.
    """

    def __init__(self) -> None:
        self._stats: dict[str, _Stat] = {}
        self._failed: list[dict] = []
        self._n_failed = 0
        self._by_reason: dict[str, int] = {}
        self._fields = 0

    def add(self, truth: dict, result: dict, field: int) -> None:
        """Add one field.

        Parameters
        ----------
        truth : dict
            ``{marker: [row, col] or None}`` (None = not visible).
        result : dict
            A :class:`fir.program.FirProgram` result.
        field : int
            Field number, kept for failed fields.
        """
        if not isinstance(truth, dict):
            raise TypeError(f"truth must be a dict {{marker: [row, col] | None}}, got {truth!r}")
        if not isinstance(result, dict) or "centres" not in result:
            raise TypeError(f"result must be a FIR result dict with 'centres', got {result!r}")
        self._fields += 1
        centres = result["centres"]
        for name, t in truth.items():
            st = self._stats.get(name)
            if st is None:
                st = self._stats[name] = _Stat()
            got = centres.get(name)
            if t is None:
                if got is not None:
                    st.false += 1
                continue
            st.expected += 1
            if got is None:
                continue
            st.found += 1
            e = math.hypot(got[0] - t[0], got[1] - t[1])
            st.sq += e * e
            if e > st.max:
                st.max = e
            if is_wrong(got, name, truth):
                st.wrong += 1
        reason = field_reason(truth, result)
        if reason:
            self._n_failed += 1
            self._by_reason[reason] = self._by_reason.get(reason, 0) + 1
            if len(self._failed) < _MAX_FAILED:
                detail = result.get("failed")
                self._failed.append({"field": int(field), "reason": reason,
                                     **({"detail": str(detail)} if detail else {})})

    def to_json(self) -> dict:
        """``{"markers": {name: {found_rate, error_px_rms, error_px_max, ...}}, "failed_fields", ...}``.

        ``failed_by_reason`` maps the kind of a failure (``"deadline"``,
        ``"bus error"``) to its number of fields, in name order.

        ``found_rate`` is found / visible (None when never visible); the
        errors are over found markers (None when none was found); ``wrong``
        finds are counted in the errors too.
        """
        markers = {}
        for name, st in self._stats.items():
            markers[name] = {
                "found_rate": st.found / st.expected if st.expected else None,
                "error_px_rms": math.sqrt(st.sq / st.found) if st.found else None,
                "error_px_max": st.max if st.found else None,
                "visible": st.expected, "found": st.found, "false_finds": st.false,
            }
            markers[name]["wrong"] = st.wrong
            markers[name]["correct_rate"] = ((st.found - st.wrong) / st.expected
                                             if st.expected else None)
        by_reason = {r: self._by_reason[r] for r in REASONS if r in self._by_reason}
        by_reason.update({r: n for r, n in self._by_reason.items() if r not in by_reason})
        return {"fields": self._fields, "markers": markers, "failed_fields": list(self._failed),
                "failed_count": self._n_failed, "failed_by_reason": by_reason}
