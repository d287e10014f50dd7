"""The robot core: the Sawyer and one grasp attempt as numbers, shared by every backend.

- :mod:`robot_core.robot`: the Sawyer (joint table, limits, FK, Jacobian, IK);
- :mod:`robot_core.sequence`: the grasp sequence as data, the steps the simulator and the real
  robot both run;
- :mod:`robot_core.motion`: joint-space plans of those steps, checked for safety before anything
  moves;
- :mod:`robot_core.feasibility`: whether the robot can carry out a grasp (the planner's robot
  check and the environment's offer);
- :mod:`robot_core.outcome`: one attempt record and the success rules, for simulated and real
  trials;
- :mod:`robot_core.trial_log`: trial logs and their summaries.

Numpy and scipy only: nothing here imports the simulator, gymnasium or ROS. The simulator
(``sawyer_grasp_env.sim``) and the replay application (``hardware``) build on it.
"""
