"""Sensor faults as pure functions of the seed and the time (no Drake).

What real touch sensors do to a reading, so a run can be tried against it
(issue 14; the systems side is :mod:`drake_tactile.systems.sensor_faults`):

- noise on the force (every 1 kHz reading) and on the contact point;
- dropouts: windows of time in which the sensor reports nothing (no contact,
  zero force), as a stalled bus or a missed packet does; the reading is
  flagged missing (``Reading.valid``), as a driver that sees no new packet
  knows;
- spurious contacts: windows in free space in which the sensor reports a
  contact that is not there, with a force just above the threshold and a
  point on the tip sphere.

Every random draw is a function of ``(seed, stream, index)`` only, through
a counter-based generator (Philox), so a reading at a given time is the same
whatever was evaluated before: runs stay deterministic and a reading does
not depend on how often a port was evaluated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Reading",
    "corrupt_force",
    "corrupt_point",
    "draw",
    "dropout_active",
    "nudge_moves",
    "spurious_reading",
    "window_active",
]

# Independent streams of random numbers, one per kind of fault.
FORCE_NOISE, POINT_NOISE, DROPOUT, SPURIOUS, SPURIOUS_DIRECTION = range(5)


def draw(seed: int, stream: int, index: int) -> np.random.Generator:
    """A generator for draw ``index`` of ``stream``: the same numbers every
    time it is asked for the same three integers. Each triple is its own
    Philox key (seed; stream and index packed in the second word), so the
    draws of neighbouring indices do not overlap."""
    mask = (1 << 64) - 1
    key = [int(seed) & mask, ((int(stream) << 48) | (int(index) & ((1 << 48) - 1)))]
    return np.random.Generator(np.random.Philox(key=key))


def window_active(
    seed: int, stream: int, t: float, duration: float, fraction: float
) -> bool:
    """Whether time ``t`` [s] falls in a faulty window: time is cut into
    windows of ``duration`` [s] and each is faulty with probability
    ``fraction``, independently."""
    if fraction <= 0.0:
        return False
    window = math.floor(t / duration + 1e-9)
    return bool(draw(seed, stream, window).random() < fraction)


@dataclass(frozen=True)
class Reading:
    """One reading of the touch sensor: the force on the tip [N] and the
    contact point [m], both in world; ``valid`` is False for a reading that
    never arrived (a dropout)."""

    force: np.ndarray
    point: np.ndarray
    valid: bool = True


def dropout_active(seed: int, t: float, fraction: float, duration: float) -> bool:
    """Whether the reading at time ``t`` [s] is missing: a dropout window of
    ``duration`` [s], each one missing with probability ``fraction``."""
    return window_active(seed, DROPOUT, t, duration, fraction)


def corrupt_force(
    force: np.ndarray,
    *,
    seed: int,
    step: int,
    t: float,
    noise_std: float,
    dropout_fraction: float,
    dropout_duration: float,
) -> np.ndarray:
    """The force reading at plant step ``step`` (time ``t``) with Gaussian
    noise of ``noise_std`` [N] per axis, or zero in a dropout window."""
    if dropout_active(seed, t, dropout_fraction, dropout_duration):
        return np.zeros(3)
    force = np.asarray(force, dtype=float)
    if noise_std > 0.0:
        force = force + noise_std * draw(seed, FORCE_NOISE, step).standard_normal(3)
    return force


def corrupt_point(
    point: np.ndarray, *, seed: int, step: int, noise_std: float
) -> np.ndarray:
    """The contact point with Gaussian noise of ``noise_std`` [m] per axis."""
    point = np.asarray(point, dtype=float)
    if noise_std <= 0.0:
        return point
    return point + noise_std * draw(seed, POINT_NOISE, step).standard_normal(3)


def spurious_reading(
    centre: np.ndarray,
    *,
    seed: int,
    t: float,
    radius: float,
    magnitude: float,
    fraction: float,
    duration: float,
) -> Reading | None:
    """A contact that is not there, or None: in a spurious window the tip
    reads a force of ``magnitude`` [N] along one random direction per window
    and a contact point on the tip sphere opposite to it (where an object
    pushing that way would touch)."""
    if not window_active(seed, SPURIOUS, t, duration, fraction):
        return None
    window = math.floor(t / duration + 1e-9)
    u = draw(seed, SPURIOUS_DIRECTION, window).standard_normal(3)
    u /= np.linalg.norm(u)
    centre = np.asarray(centre, dtype=float)
    return Reading(force=magnitude * u, point=centre - radius * u)


def nudge_moves(
    offset, *, start: float, duration: float, time_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """The nudge as one equal move per plant step: the times [s] of the
    moves and the move [m] made at each, ``offset`` in all over
    ``duration`` from ``start``. Moving the object at every step is what a
    steady motion looks like to a discrete plant; in coarser jumps each
    one is an impact (50 moves of 0.4 mm for 2 cm in 0.5 s gave a 5.15 N
    peak at the first, where one per 1 ms step gave 3.22 N;
    docs/reliability.md)."""
    count = max(1, round(float(duration) / float(time_step)))
    times = float(start) + float(duration) * np.arange(count) / count
    return times, np.asarray(offset, dtype=float) / count
