"""Per-marker accuracy: found rate, errors, wrong finds, failed fields."""

import math

import pytest

from fir.accuracy import MarkerAccuracy


def test_found_rate_and_errors():
    """Errors are Euclidean in (field line, pixel) units; hidden markers do not count."""
    acc = MarkerAccuracy(tolerance=5.0)
    acc.add({"a": [10, 10], "b": [50, 50]}, {"centres": {"a": [13, 14], "b": None}}, 0)
    acc.add({"a": [10, 10], "b": None}, {"centres": {"a": [10, 10], "b": [1, 1]}}, 1)
    acc.add({"a": [10, 10], "b": [50, 50]}, {"centres": {"a": [30, 10], "b": [50, 51]},
                                             "failed": "deadline"}, 2)
    out = acc.to_json()
    a, b = out["markers"]["a"], out["markers"]["b"]
    assert a["found_rate"] == 1.0 and a["visible"] == 3
    assert a["error_px_max"] == 20.0
    assert a["error_px_rms"] == pytest.approx(math.sqrt((25 + 0 + 400) / 3))
    assert a["wrong"] == 1 and a["correct_rate"] == pytest.approx(2 / 3)
    assert b["found_rate"] == 0.5 and b["false_finds"] == 1 and b["wrong"] == 0
    assert out["failed_fields"] == [{"field": 2, "reason": "deadline"}]
    assert out["failed_count"] == 1


def test_no_tolerance_no_wrong_key():
    """Without a tolerance no find is judged wrong."""
    acc = MarkerAccuracy()
    acc.add({"a": [0, 0]}, {"centres": {"a": [100, 100]}}, 0)
    assert "wrong" not in acc.to_json()["markers"]["a"]


@pytest.mark.parametrize("bad", [0, -1, "x"])
def test_bad_tolerance_refused(bad):
    """A tolerance must be a positive number."""
    with pytest.raises(ValueError, match="tolerance"):
        MarkerAccuracy(tolerance=bad)
