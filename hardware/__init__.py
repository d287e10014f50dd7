"""The robot layer and the real-robot replay.

- :mod:`hardware.robot`: the Sawyer as numbers (joint table, limits, FK, Jacobian, IK), numpy only;
- :mod:`hardware.sequence`: the grasp sequence as data, shared by the simulator and the robot;
- :mod:`hardware.outcome`: one attempt record for simulated and real trials;
- :mod:`hardware.calibration`: the object's pose from AR-tag readings;
- :mod:`hardware.motion`: joint-space plans, checked for safety before anything moves;
- :mod:`hardware.replay`, :mod:`hardware.streaming`: running a plan on a backend (the simulator,
  rosbridge, or rospy inside a ROS workspace), with :mod:`hardware.trial_log`.

Nothing here imports PyBullet, gymnasium or ROS at import time; the backends load them lazily.
"""
