"""tsd.ros's scan handling and stops, against references computed independently here.

The scans are made from known geometry: a robot in a rectangular room, each sample's range the
exact distance from the laser along its ray, then written as each lidar writes "no return"
(LDS-01: 0.0, LDS-02: NaN / inf). The reference bins them with plain loops and explicit angle
arithmetic, not the module's vectorised sector index.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from tsd.ros import LaserMount, ScanMessage, StopReason, Watchdog, beams_from_scan

ROOM = (0.0, 0.0, 4.0, 3.0)  # x0, y0, x1, y1


def ray_to_room(ox: float, oy: float, a: float) -> float:
    """Distance from (ox, oy) inside ROOM along direction a to the room's wall."""
    x0, y0, x1, y1 = ROOM
    c, s = math.cos(a), math.sin(a)
    best = math.inf
    for t in (
        (x1 - ox) / c if c > 1e-12 else math.inf,
        (x0 - ox) / c if c < -1e-12 else math.inf,
        (y1 - oy) / s if s > 1e-12 else math.inf,
        (y0 - oy) / s if s < -1e-12 else math.inf,
    ):
        if 0 < t < best:
            best = t
    return best


def make_scan(robot, heading, mount, n, angle_min, sensor_max, no_return, drop=0.0, seed=0):
    """A scan of ROOM from the laser at `mount` on a robot at `robot` with `heading`."""
    rng = random.Random(seed)
    lx = robot[0] + mount.x * math.cos(heading) - mount.y * math.sin(heading)
    ly = robot[1] + mount.x * math.sin(heading) + mount.y * math.cos(heading)
    inc = 2 * math.pi / n
    ranges = []
    for k in range(n):
        a = heading + mount.yaw + angle_min + k * inc
        d = ray_to_room(lx, ly, a)
        if d > sensor_max or rng.random() < drop:
            ranges.append(no_return(rng))
        else:
            ranges.append(d)
    return ScanMessage(ranges, angle_min, inc, 0.12, sensor_max)


def reference(scan, mount, n_beams=24, lo=0.12, hi=3.5):
    """Plain-loop binning: each valid return into the robot frame, into the beam whose sector
    [centre - w/2, centre + w/2) holds its direction; minimum per beam; none -> hi."""
    w = 2 * math.pi / n_beams
    best = [hi] * n_beams
    for k, r in enumerate(scan.ranges):
        if not (isinstance(r, float) and math.isfinite(r)) or r <= 0:
            continue
        if r < scan.range_min or r > scan.range_max:
            continue
        a = scan.angle_min + k * scan.angle_increment + mount.yaw
        px = mount.x + r * math.cos(a)
        py = mount.y + r * math.sin(a)
        d = math.hypot(px, py)
        th = math.atan2(py, px)
        for i in range(n_beams):
            diff = (th - i * w + math.pi) % (2 * math.pi) - math.pi
            if -w / 2 <= diff < w / 2:
                best[i] = min(best[i], d)
                break
    return np.array([min(max(b, lo), hi) / hi for b in best], dtype=np.float32)


def test_lds01_360_samples_with_zeros():
    mount = LaserMount()
    scan = make_scan((1.0, 1.2), 0.3, mount, 360, 0.0, 3.5, lambda _r: 0.0, drop=0.1)
    assert sum(1 for r in scan.ranges if r == 0.0) > 30  # far walls and dropouts
    got = beams_from_scan(scan, mount=mount)
    np.testing.assert_allclose(got, reference(scan, mount), atol=1e-6)
    # A zero is no return, never an obstacle at the minimum range.
    assert got.min() > 0.12 / 3.5 + 1e-3


def test_lds02_250_samples_with_nan_and_inf():
    mount = LaserMount()

    def missing(rng):
        return rng.choice([math.nan, math.inf])

    scan = make_scan((2.5, 1.0), -1.1, mount, 250, -math.pi, 8.0, missing, drop=0.15, seed=3)
    got = beams_from_scan(scan, mount=mount)
    np.testing.assert_allclose(got, reference(scan, mount), atol=1e-6)
    assert np.all(np.isfinite(got))


def test_angle_min_not_zero_and_laser_mounted_backwards():
    mount = LaserMount(x=-0.03, y=0.01, yaw=math.pi)
    scan = make_scan((1.5, 2.0), 2.0, mount, 360, -2.0, 3.5, lambda _r: 0.0, seed=5)
    got = beams_from_scan(scan, mount=mount)
    np.testing.assert_allclose(got, reference(scan, mount), atol=1e-6)
    # Beam 0 looks along the heading: from (1.5, 2.0) at 2 rad, the first wall ahead is
    # y = 3 at 1.0 / sin(2) = 1.10 m; the reversed laser must not swap front and back.
    ahead = ray_to_room(1.5, 2.0, 2.0)
    assert got[0] * 3.5 <= ahead + 1e-3
    assert got[0] * 3.5 > ahead - 0.15


def test_sensor_range_max_below_the_models():
    mount = LaserMount()
    scan = make_scan((0.6, 0.6), 0.0, mount, 360, 0.0, 3.0, lambda _r: 0.0)
    got = beams_from_scan(scan, mount=mount)
    np.testing.assert_allclose(got, reference(scan, mount), atol=1e-6)
    # Looking into the far corner (5 m of room away, beyond the sensor's 3 m): no return reads
    # as the model's maximum, 1.0, not as 3.0 / 3.5.
    far = int(round(math.atan2(3.0 - 0.6, 4.0 - 0.6) / (2 * math.pi / 24)))
    assert got[far] == pytest.approx(1.0)


def test_bad_scans_are_refused_with_the_field():
    ok = ScanMessage([1.0] * 10, 0.0, 0.1, 0.1, 3.5)
    with pytest.raises(ValueError, match="angle_increment"):
        beams_from_scan(ScanMessage([1.0] * 10, 0.0, 0.0, 0.1, 3.5))
    with pytest.raises(ValueError, match="n_beams"):
        beams_from_scan(ok, n_beams=0)
    with pytest.raises(ValueError, match="model range"):
        beams_from_scan(ok, min_range=2.0, max_range=1.0)


def test_watchdog_stops_within_one_period():
    w = Watchdog(control_period_s=0.2, max_box_jump_m=0.3)
    assert w.check(0.0) is StopReason.NO_SCAN
    t = 0.0
    for _ in range(10):
        w.scan(t)
        w.pose(t)
        w.box(t, 1.0 + t * 0.05, 1.0)
        t += 0.2
        assert w.check(t) is None
    # The scan stops: within one period of its turning two periods old, the robot stops.
    last_scan = t - 0.2
    w.pose(t)
    w.box(t, 1.0 + t * 0.05, 1.0)
    assert w.check(last_scan + 0.4) is None
    assert w.check(last_scan + 0.4 + 0.2) is StopReason.STALE_SCAN
    # Fresh again, then the box pose is lost.
    t = last_scan + 0.6
    w.scan(t)
    w.pose(t)
    assert w.check(t + 0.2) is StopReason.BOX_LOST
    # The box is found again (after a loss a new estimate is not a jump), then jumps 0.5 m.
    w.box(t + 0.2, 1.52, 1.0)
    assert w.check(t + 0.2) is None
    w.box(t + 0.4, 2.02, 1.0)
    w.scan(t + 0.4)
    w.pose(t + 0.4)
    assert w.check(t + 0.4) is StopReason.BOX_JUMP
    w.box(t + 0.6, 2.04, 1.0)
    assert w.check(t + 0.6) is None


def test_watchdog_refuses_bad_settings():
    with pytest.raises(ValueError, match="control_period_s"):
        Watchdog(control_period_s=0.0)
