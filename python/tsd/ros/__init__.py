"""The ROS-free core of tsd's robot nodes: turning what a robot publishes into what a policy reads.

Nothing here imports ROS, so it is tested without a master and shared by a ROS 1 or ROS 2
adapter:

- :func:`tsd.ros.scan.beams_from_scan`: a ``sensor_msgs/LaserScan`` (its ranges, angles and
  limits, and the laser's mounting on the robot) into the model's lidar beams, binned by angle;
- :class:`tsd.ros.safety.Watchdog`: the stops (a stale scan or pose, a lost or jumping box pose);
- :mod:`tsd.ros.core`: the push node's logic (:class:`tsd.ros.core.PushCore`) and the message
  conversions, for any object with the ROS message's fields (ROS 1's :mod:`tsd.ros.push` and
  ROS 2's :mod:`tsd.ros2.push` are thin adapters over it).
"""

from tsd.ros.safety import StopReason, Watchdog
from tsd.ros.scan import LaserMount, ScanMessage, beams_from_scan

__all__ = ["LaserMount", "ScanMessage", "StopReason", "Watchdog", "beams_from_scan"]
