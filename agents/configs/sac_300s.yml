# agents/configs/sac.yml at the common wall-clock budget of docs/learned-baselines.md:
# wall_budget_s seconds of training (riser-gym's key; n_timesteps is only an upper bound).
# Everything else is sac.yml's (tests/test_learned_recipes.py checks it).
RiserVessel-v0:
  n_envs: 4
  n_timesteps: !!float 1e7
  wall_budget_s: 300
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
  use_sde: true
  sde_sample_freq: 64
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-3)"
