"""tsd on ROS 2: ``python -m tsd.ros2.push``, a thin rclpy adapter over the ROS-free core of
:mod:`tsd.ros` (the same scan binning, watchdog and transport controller as the ROS 1 node).

rclpy is imported only inside :func:`tsd.ros2.push.main`, so the message handling here is
importable, and tested, without ROS 2 (tests/test_ros2_cdr.py, against ROS 2's message
definitions through ``rosbags``).
"""
