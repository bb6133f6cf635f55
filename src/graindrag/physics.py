"""Closed-form results used for time steps, tests and analysis."""

from __future__ import annotations

import math

HERTZ_CONSTANT = 2.9432751843247047  # (4/5) B(2/5, 1/2)


def hertz_contact_time(m_eff: float, kappa: float, speed: float) -> float:
    """Duration of an undamped 2-body Hertz contact, F = kappa delta^(3/2), at impact ``speed``.

    ``t_c = 2.9432 (5 m_eff / (4 kappa))^(2/5) v^(-1/5)`` (Landau & Lifshitz; the constant is
    2 * integral_0^1 dx / sqrt(1 - x^(5/2)) = (4/5) B(2/5, 1/2) = 2.943275...).
    """
    if m_eff <= 0 or kappa <= 0 or speed <= 0:
        raise ValueError("hertz_contact_time needs m_eff, kappa and speed > 0")
    return HERTZ_CONSTANT * (5.0 * m_eff / (4.0 * kappa)) ** 0.4 * speed ** (-0.2)


def hertz_max_overlap(m_eff: float, kappa: float, speed: float) -> float:
    """Largest overlap of an undamped Hertz collision: (5 m_eff v^2 / (4 kappa))^(2/5)."""
    return (5.0 * m_eff * speed**2 / (4.0 * kappa)) ** 0.4


def froude(speed: float, gravity: float, diameter: float) -> float:
    """Froude number Fr = V^2 / (g d_I) (paper, Sec. II)."""
    return speed**2 / (gravity * diameter)


def trail_onset_speed(d_grain: float, d_intruder: float, gravity: float) -> float:
    """Speed above which a trail opens behind the intruder, V = sqrt((d + d_I) g / 2) (Sec. IV).

    A grain falling one effective radius (d + d_I)/2 takes longer than the intruder needs to
    move past it.
    """
    return math.sqrt((d_grain + d_intruder) * gravity / 2.0)
