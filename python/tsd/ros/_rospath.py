"""Make ROS 1's Python packages importable from a virtual environment.

Debian ships rospy and the message packages for its system Python 3.11 in
``/usr/lib/python3/dist-packages``; a virtualenv (which holds the tsd wheel) does not see them.
Importing this module appends that folder to ``sys.path`` when ``rospy`` is not importable
otherwise, *after* the environment's own packages, so the environment's numpy and tsd win.
``TSD_ROS_PYTHONPATH`` names other folders to try (``:``-separated).
"""

from __future__ import annotations

import importlib.util
import os
import sys

_FOLDERS = [p for p in os.environ.get("TSD_ROS_PYTHONPATH", "").split(":") if p] + [
    "/usr/lib/python3/dist-packages"
]

if importlib.util.find_spec("rospy") is None:
    for folder in _FOLDERS:
        if os.path.isdir(os.path.join(folder, "rospy")) and folder not in sys.path:
            sys.path.append(folder)
            break
