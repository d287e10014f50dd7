# SAC for SawyerGrasp-v0 (continuous actions: select_residual and residual).
SawyerGrasp-v0-select_residual:
  policy: MlpPolicy
  n_timesteps: 12000
  n_envs: 1
  learning_starts: 256
  batch_size: 128
  buffer_size: 50000
  learning_rate: 3.0e-4
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}
SawyerGrasp-v0-residual:
  policy: MlpPolicy
  n_timesteps: 12000
  n_envs: 1
  learning_starts: 256
  batch_size: 128
  buffer_size: 50000
  learning_rate: 3.0e-4
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}
