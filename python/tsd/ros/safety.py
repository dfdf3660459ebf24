"""The stops of a robot node: when the controller must publish a zero velocity.

A policy acts on a scan and poses that are at most a control period old. The watchdog stops
the robot when:

- the last scan, or the last robot pose, is older than ``max_age_periods`` control periods
  (default 2): the sensor or the odometry has stopped;
- the box's pose is older than that: the box is lost (out of the tag camera's view, say);
- the box's pose jumped by more than ``max_box_jump_m`` between two estimates closer in time
  than ``max_age_periods`` periods: the estimate is implausible (a mis-detected tag).

It is pure bookkeeping on timestamps and positions (seconds, metres), so the same class serves
ROS 1, ROS 2 and tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum


class StopReason(StrEnum):
    """Why the watchdog stops the robot."""

    NO_SCAN = "no scan yet"
    STALE_SCAN = "scan older than the allowed age"
    NO_POSE = "no robot pose yet"
    STALE_POSE = "robot pose older than the allowed age"
    BOX_LOST = "box pose lost"
    BOX_JUMP = "box pose jumped"


@dataclass
class Watchdog:
    """Tracks the ages of the inputs and the box pose's plausibility."""

    control_period_s: float = 0.2
    max_age_periods: float = 2.0
    max_box_jump_m: float = 0.3
    _scan_t: float | None = field(default=None, repr=False)
    _pose_t: float | None = field(default=None, repr=False)
    _box_t: float | None = field(default=None, repr=False)
    _box_xy: tuple[float, float] | None = field(default=None, repr=False)
    _jumped: bool = field(default=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("control_period_s", "max_age_periods", "max_box_jump_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v!r}: must be a finite number greater than 0")

    @property
    def max_age_s(self) -> float:
        """The oldest an input may be, s."""
        return self.control_period_s * self.max_age_periods

    def scan(self, t: float) -> None:
        """A scan stamped ``t`` arrived."""
        self._scan_t = t

    def pose(self, t: float) -> None:
        """A robot pose (odometry) stamped ``t`` arrived."""
        self._pose_t = t

    def box(self, t: float, x: float, y: float) -> None:
        """A box pose stamped ``t`` at ``(x, y)`` arrived; a jump is remembered until the next
        plausible estimate."""
        if self._box_xy is not None and self._box_t is not None:
            dt = t - self._box_t
            jump = math.hypot(x - self._box_xy[0], y - self._box_xy[1])
            self._jumped = dt <= self.max_age_s and jump > self.max_box_jump_m
        self._box_t, self._box_xy = t, (x, y)

    def check(self, now: float) -> StopReason | None:
        """The reason to stop at time ``now``, or ``None`` when every input is fresh."""
        if self._scan_t is None:
            return StopReason.NO_SCAN
        if now - self._scan_t > self.max_age_s:
            return StopReason.STALE_SCAN
        if self._pose_t is None:
            return StopReason.NO_POSE
        if now - self._pose_t > self.max_age_s:
            return StopReason.STALE_POSE
        if self._box_t is None or now - self._box_t > self.max_age_s:
            return StopReason.BOX_LOST
        if self._jumped:
            return StopReason.BOX_JUMP
        return None
