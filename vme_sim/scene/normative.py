"""Normative sagittal joint angles of walking, as a compact Fourier series.

The gait scene drives its three-link leg with the joint angles of normal
walking.  The numbers come from Winter's published table (normal cadence:
hip, knee and ankle angle at 51 points, 0, 2, ..., 100 % of the gait cycle,
starting at heel strike).  This module keeps only a Fourier series fitted to
that table, so the project runs without the table itself; :func:`fit_fourier`
and :func:`read_winter_csv` let a test refit the series from the CSV and
check the literals below.

Sign conventions are Winter's: hip flexion +, knee flexion +, ankle
dorsiflexion +, in degrees.  The phase is the fraction of the gait cycle,
0 at heel strike of the filmed leg; the series is periodic with period 1.

Fit quality (8 harmonics, least squares on all 51 rows, coefficients rounded
to 4 decimals): largest error 0.25 deg (hip), 0.93 deg (knee), 0.55 deg
(ankle).  The knee's largest error is at 0 / 100 %, where the table itself is
not periodic (3.97 deg at 0 %, 2.21 deg at 100 %): the series must pass
between the two.

References
----------
Winter, D. A., *Biomechanics and Motor Control of Human Gait*, normal cadence
table; taken from the file ``data/Winter_normal.csv`` of
mechmotum/gait-closed-loop-id (MIT licence).
Keemink, Hoek van Dijke and Snijders (1991), Med. & Biol. Eng. & Comput. 29,
70-74, section 2 (the leg as three rigid links, side view of gait).
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "HARMONICS", "CYCLE_S", "SPEED_M_S", "JOINTS", "COEFFICIENTS", "MAX_FIT_ERROR_DEG",
    "WinterTable", "fourier_design", "fit_fourier", "evaluate", "evaluate_rate",
    "joint_angles_deg", "read_winter_csv",
]

HARMONICS: int = 8
"""Harmonics of the stored series."""
CYCLE_S: float = 1.1396
"""Gait-cycle duration of Winter's table (s): the default stride time."""
SPEED_M_S: float = 1.325
"""Walking speed of Winter's table (the file writes "s."; it is m/s)."""
JOINTS: tuple[str, ...] = ("hip", "knee", "ankle")

# Winter, Biomechanics and Motor Control of Human Gait, normal cadence; table via
# mechmotum/gait-closed-loop-id (MIT licence), data/Winter_normal.csv.
# Layout of each tuple: a0, a1, b1, a2, b2, ..., a8, b8 for
#   angle(phase) = a0 + sum_k a_k cos(2 pi k phase) + b_k sin(2 pi k phase)   [deg]
COEFFICIENTS: dict[str, tuple[float, ...]] = {
    "hip": (6.9918, 15.3690, -4.3973, -2.8295, -1.2747, -0.3015, 1.5417, -0.0162, -0.2254,
            -0.2649, 0.1759, 0.0393, 0.1321, 0.0326, 0.0208, 0.0606, -0.0038),
    "knee": (24.7644, -3.8902, -19.9445, -15.3883, 8.6285, -1.1312, 4.9853, -1.1673, 0.7241,
             -0.4486, 1.0027, 0.1467, 0.3295, 0.0545, 0.1379, 0.1022, 0.0851),
    "ankle": (-0.4811, -0.6170, 7.9706, 1.7146, -6.5896, -3.7150, 0.2373, 1.9543, 0.0905,
              0.3778, -1.1520, 0.3309, -0.0459, 0.3750, -0.2206, 0.0956, -0.1589),
}
"""Fourier coefficients (deg) of each joint angle over the gait phase."""

MAX_FIT_ERROR_DEG: dict[str, float] = {"hip": 0.3, "knee": 1.0, "ankle": 0.6}
"""Stated tolerance: the series reproduces every row of the table within these."""


@dataclass(frozen=True)
class WinterTable:
    """Winter's table as read from the CSV.

    Attributes
    ----------
    phase : ndarray, shape (51,)
        Fraction of the gait cycle, 0..1.
    hip, knee, ankle : ndarray, shape (51,)
        Joint angles in degrees (hip flexion +, knee flexion +, dorsiflexion +).
    cycle_s, speed_m_s : float
        Gait-cycle duration and walking speed stated in the file's header.
    """

    phase: np.ndarray
    hip: np.ndarray
    knee: np.ndarray
    ankle: np.ndarray
    cycle_s: float
    speed_m_s: float

    def angles(self, joint: str) -> np.ndarray:
        """The column of ``joint`` (one of :data:`JOINTS`)."""
        if joint not in JOINTS:
            raise ValueError(f"joint must be one of {JOINTS}, got {joint!r}")
        return getattr(self, joint)


def fourier_design(phase: np.ndarray, harmonics: int = HARMONICS) -> np.ndarray:
    """Design matrix [1, cos 2 pi k p, sin 2 pi k p, ...], shape (len(phase), 2*harmonics+1)."""
    if not isinstance(harmonics, int) or isinstance(harmonics, bool) or harmonics < 0:
        raise ValueError(f"harmonics must be a whole number >= 0, got {harmonics!r}")
    p = np.asarray(phase, dtype=float).reshape(-1)
    k = np.arange(1, harmonics + 1)
    arg = 2 * np.pi * p[:, None] * k[None, :]
    out = np.empty((p.size, 2 * harmonics + 1))
    out[:, 0] = 1.0
    out[:, 1::2] = np.cos(arg)
    out[:, 2::2] = np.sin(arg)
    return out


def fit_fourier(phase: np.ndarray, values: np.ndarray, harmonics: int = HARMONICS) -> np.ndarray:
    """Least-squares Fourier series (period 1) through ``values`` at ``phase``.

    Returns
    -------
    ndarray, shape (2*harmonics+1,)
        a0, a1, b1, ..., in the layout of :data:`COEFFICIENTS`.
    """
    p = np.asarray(phase, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float).reshape(-1)
    if p.shape != v.shape:
        raise ValueError(f"phase and values must have the same length, got {p.size} and {v.size}")
    if p.size < 2 * harmonics + 1:
        raise ValueError(f"need at least {2 * harmonics + 1} points for {harmonics} harmonics, "
                         f"got {p.size}")
    coef, *_ = np.linalg.lstsq(fourier_design(p, harmonics), v, rcond=None)
    return coef


def _harmonics_of(coef: np.ndarray) -> int:
    if coef.ndim != 1 or coef.size % 2 != 1:
        raise ValueError(f"coefficients must be a 1-D array of odd length, got shape {coef.shape}")
    return (coef.size - 1) // 2


def evaluate(coef, phase) -> np.ndarray:
    """Value of the series ``coef`` at ``phase`` (any shape; period 1)."""
    c = np.asarray(coef, dtype=float)
    h = _harmonics_of(c)
    p = np.asarray(phase, dtype=float)
    arg = 2 * np.pi * p[..., None] * np.arange(1, h + 1)
    return c[0] + np.cos(arg) @ c[1::2] + np.sin(arg) @ c[2::2]


def evaluate_rate(coef, phase) -> np.ndarray:
    """Derivative of the series with respect to the phase (units per cycle)."""
    c = np.asarray(coef, dtype=float)
    h = _harmonics_of(c)
    p = np.asarray(phase, dtype=float)
    k = np.arange(1, h + 1)
    arg = 2 * np.pi * p[..., None] * k
    w = 2 * np.pi * k
    return -np.sin(arg) @ (w * c[1::2]) + np.cos(arg) @ (w * c[2::2])


def joint_angles_deg(phase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normative (hip, knee, ankle) angles in degrees at ``phase`` (fraction of cycle)."""
    return tuple(evaluate(COEFFICIENTS[j], phase) for j in JOINTS)  # type: ignore[return-value]


def _header_number(row: list[str], path: Path) -> float:
    for cell in row[1:]:
        cell = cell.strip()
        if cell:
            try:
                return float(cell)
            except ValueError:
                break
    raise ValueError(f"{path}: header line {row!r} has no number")


def read_winter_csv(path: str | os.PathLike) -> WinterTable:
    """Read Winter's normal-cadence table (the layout of ``Winter_normal.csv``).

    Four header rows (title, cycle duration, walking speed, blank), two rows of
    column names and units, then one row per sample: sample, % gait cycle,
    two empty cells, hip, knee, ankle angle, ...

    Raises
    ------
    ValueError
        Naming the file, if it does not have that layout.
    """
    p = Path(path)
    with open(p, newline="", encoding="utf-8-sig") as fh:
        rows = list(csv.reader(fh))
    if len(rows) < 7:
        raise ValueError(f"{p}: too short for Winter's table ({len(rows)} lines)")
    cycle_s = _header_number(rows[1], p)
    speed = _header_number(rows[2], p)
    data = []
    for i, r in enumerate(rows[6:], start=7):
        if not r or not r[0].strip():
            continue
        try:
            data.append([float(r[1]), float(r[4]), float(r[5]), float(r[6])])
        except (ValueError, IndexError):
            raise ValueError(f"{p}: line {i} is not a row of numbers: {r!r}") from None
    if not data:
        raise ValueError(f"{p}: no data rows")
    a = np.array(data)
    return WinterTable(phase=a[:, 0] / 100.0, hip=a[:, 1], knee=a[:, 2], ankle=a[:, 3],
                       cycle_s=cycle_s, speed_m_s=speed)
