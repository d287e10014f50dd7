"""The Sawyer and its electric gripper in PyBullet, and the SawyerGrasp-v0 Gymnasium environment.

``import sawyer_grasp_env`` registers ``SawyerGrasp-v0`` (PyBullet loads only when an environment
or a simulator is created)::

    import gymnasium as gym
    import sawyer_grasp_env  # noqa: F401
    env = gym.make("SawyerGrasp-v0")
"""

import gymnasium

# No passive env checker: gymnasium 1.4's marks its first reset checked before running it, so a
# first reset that raises (a bad seed) left every later step failing inside the checker. The
# test suite runs gymnasium's full check_env on the environment instead.
gymnasium.register(
    id="SawyerGrasp-v0",
    entry_point="sawyer_grasp_env.env:SawyerGraspEnv",
    max_episode_steps=10,
    disable_env_checker=True,
)
