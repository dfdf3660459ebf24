"""A lidar scan as a ROS ``sensor_msgs/LaserScan`` carries it, into the model's beams.

The model's observation has ``n`` beams (24 for the shipped models), beam ``i`` pointing
``2 pi i / n`` counter-clockwise from the robot's heading, measured from the robot's centre, as
the simulator casts them. A real scan differs in every respect, and each is handled here:

- **Sample count and angles.** LDS-01 publishes 360 samples, LDS-02 about 230-260, from
  ``angle_min`` in steps of ``angle_increment`` in the laser's frame. Picking every k-th sample
  is wrong: beam ``i`` is the *minimum* of the valid returns in its sector, the angles within
  ``pi / n`` of its direction (the nearest thing that beam could see).
- **No return.** LDS-01 writes 0.0, LDS-02 NaN or inf. A reading that is not finite, or is
  outside ``[range_min, range_max]`` of the message, is no return; a sector with no valid
  return reads as the model's maximum range (as the simulator reads a beam that hits nothing).
  A 0.0 is never a collision.
- **Mounting.** The laser sits at ``mount.xy`` on the robot with yaw ``mount.yaw`` (180 deg on
  a laser mounted backwards). Each return is moved into the robot's frame before it is binned:
  its range and angle are measured from the robot's centre.
- **Range.** Readings are clamped to the model's ``[min_range, max_range]`` and divided by
  ``max_range``, as the simulator's beams are. A sensor whose ``range_max`` is below the
  model's still reads "no return" as the model's maximum.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class LaserMount:
    """Where the laser sits on the robot: offset (x forward, y left, m) and yaw (rad)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True)
class ScanMessage:
    """The fields of a ``sensor_msgs/LaserScan`` that the beams depend on."""

    ranges: Sequence[float] | NDArray[np.floating]
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    stamp: float = 0.0


def _check(
    scan: ScanMessage, n_beams: int, min_range: float, max_range: float
) -> NDArray[np.float64]:
    if n_beams < 1:
        raise ValueError(f"n_beams = {n_beams}: the model needs at least one beam")
    if not (math.isfinite(min_range) and math.isfinite(max_range) and 0 < min_range < max_range):
        raise ValueError(f"model range {min_range}..{max_range} m: need 0 < min < max, finite")
    if not (math.isfinite(scan.angle_min) and math.isfinite(scan.angle_increment)):
        raise ValueError(
            f"scan angle_min {scan.angle_min}, angle_increment {scan.angle_increment}: not finite"
        )
    if scan.angle_increment == 0.0:
        raise ValueError("scan angle_increment is 0: the samples' angles are unknown")
    r = np.asarray(scan.ranges, dtype=np.float64)
    if r.ndim != 1:
        raise ValueError(f"scan ranges have shape {r.shape}: expected one value per sample")
    return r


def beams_from_scan(
    scan: ScanMessage,
    n_beams: int = 24,
    min_range: float = 0.12,
    max_range: float = 3.5,
    mount: LaserMount = LaserMount(),
) -> NDArray[np.float32]:
    """The model's ``n_beams`` lidar values (ranges / ``max_range``, in the robot's frame).

    Beam ``i`` is the minimum valid return whose direction from the robot's centre lies within
    ``pi / n_beams`` of ``2 pi i / n_beams`` (half-open sectors, so each return lands in one
    beam); a sector without a valid return reads 1.0 (the maximum range).
    """
    r = _check(scan, n_beams, min_range, max_range)
    angles = scan.angle_min + scan.angle_increment * np.arange(r.size, dtype=np.float64)
    lo = scan.range_min if math.isfinite(scan.range_min) else 0.0
    hi = scan.range_max if math.isfinite(scan.range_max) else math.inf
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r > 0.0) & (r >= lo) & (r <= hi)
    r, angles = r[valid], angles[valid]
    # Each return into the robot's frame: the laser's offset and yaw.
    a = angles + mount.yaw
    px = mount.x + r * np.cos(a)
    py = mount.y + r * np.sin(a)
    dist = np.hypot(px, py)
    theta = np.arctan2(py, px)
    width = 2.0 * math.pi / n_beams
    # Sector i is [theta_i - width/2, theta_i + width/2).
    idx = np.floor((theta + width / 2.0) / width).astype(np.int64) % n_beams
    out = np.full(n_beams, max_range, dtype=np.float64)
    np.minimum.at(out, idx, dist)
    out = np.clip(out, min_range, max_range)
    return (out / max_range).astype(np.float32)
