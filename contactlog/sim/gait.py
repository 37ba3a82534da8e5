"""Periodic gait schedules: which foot is in swing when, and how far through it."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["GAITS", "Gait"]


@dataclass(frozen=True)
class Gait:
    """A periodic gait: period, duty factor and per-leg phase offsets (LF, RF, LH, RH order)."""

    name: str
    period: float
    duty: float
    """Fraction of the period a foot spends in stance."""
    offsets: tuple[float, float, float, float]
    """Phase at which each leg's swing starts, LF RF LH RH."""
    speed: float
    """Forward speed command, m/s."""
    clearance: float
    """Swing apex above the lift-off/touch-down line, m."""

    def swing_phase(self, leg: int, t: float) -> float | None:
        """Progress 0..1 through the swing of `leg` at time `t` (from the gait start), else None."""
        if t < 0.0:
            return None
        phase = (t / self.period - self.offsets[leg]) % 1.0
        swing = 1.0 - self.duty
        return phase / swing if phase < swing else None

    def time_in_stance(self, leg: int, t: float) -> float:
        """Seconds since the scheduled touch-down of `leg` at `t` (0 in swing or before start)."""
        if t < 0.0:
            return 0.0
        phase = (t / self.period - self.offsets[leg]) % 1.0
        return max(phase - (1.0 - self.duty), 0.0) * self.period

    @property
    def swing_time(self) -> float:
        """Seconds per swing."""
        return (1.0 - self.duty) * self.period

    @property
    def stance_time(self) -> float:
        """Seconds per stance."""
        return self.duty * self.period


GAITS: dict[str, Gait] = {
    # Diagonal pairs LF+RH and RF+LH; short four-foot phases between the pairs.
    "trot": Gait("trot", period=0.5, duty=0.58, offsets=(0.0, 0.5, 0.5, 0.0), speed=0.4,
                 clearance=0.09),
    # Crawl: one foot at a time, LH -> LF, sway, RH -> RF, sway; three or four feet down.
    "walk": Gait("walk", period=2.4, duty=0.85, offsets=(0.15, 0.65, 0.0, 0.5), speed=0.1,
                 clearance=0.08),
}
