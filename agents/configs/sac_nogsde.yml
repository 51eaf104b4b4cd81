# agents/configs/sac_sbx.yml trained with SB3's torch SAC (no library key): sac.yml without gSDE
# (use_sde, sde_sample_freq and log_std_init left out), so that SB3 against SBX at the same
# training time compares the learners' speed alone. tests/test_sbx_sac.py checks it is
# sac_sbx.yml without its library key.
RiserVessel-v0:
  n_envs: 4
  n_timesteps: !!float 1.5e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"
