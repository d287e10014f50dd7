# PPO for SawyerGrasp-v0, one section per action mode (rl-zoo layout: hyperparameters by env id).
# Episodes are one grasp long, so rollouts are short and the discount is irrelevant.
SawyerGrasp-v0-select_residual:
  policy: MlpPolicy
  n_timesteps: 12000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  ent_coef: 0.01
  policy_kwargs: {net_arch: [128, 128]}
SawyerGrasp-v0-select:
  policy: MlpPolicy
  n_timesteps: 12000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  ent_coef: 0.01
  policy_kwargs: {net_arch: [128, 128]}
SawyerGrasp-v0-residual:
  policy: MlpPolicy
  n_timesteps: 12000
  n_envs: 2
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  ent_coef: 0.0
  policy_kwargs: {net_arch: [128, 128]}
