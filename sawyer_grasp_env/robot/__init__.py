"""The Sawyer arm and the Rethink electric gripper: URDF and forward kinematics."""
