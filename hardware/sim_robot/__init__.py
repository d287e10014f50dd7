"""``sawyer-grasp sim-robot``: the simulated Sawyer behind a rosbridge websocket, so that
``sawyer-grasp replay --backend rosbridge`` runs its whole real-robot path (calibration,
streaming, gripper, judging, logging) against physics in real time.

:mod:`hardware.sim_robot.gripper` is Intera's IO view of the gripper (pure),
:mod:`hardware.sim_robot.device` the robot and its object in PyBullet, and
:mod:`hardware.sim_robot.bridge` the rosbridge server.
"""
