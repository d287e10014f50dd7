# MaskablePPO (sb3-contrib) for SawyerGrasp-v0's discrete selection, masking empty slots.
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
