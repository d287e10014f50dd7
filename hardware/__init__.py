"""The replay application: running chosen grasps on the simulated or the real Sawyer.

It builds on the robot core (:mod:`robot_core`: kinematics, the grasp sequence, the motion
check, the outcome, trial logs) and adds:

- :mod:`hardware.calibration`: the object's pose from AR-tag readings;
- :mod:`hardware.replay`, :mod:`hardware.streaming`: running a plan on a backend (the simulator,
  rosbridge, or rospy inside a ROS workspace), logging each trial;
- :mod:`hardware.sim_robot`: the simulated Sawyer behind a rosbridge websocket.

Nothing here imports PyBullet, gymnasium or ROS at import time; the backends load them lazily.
"""
