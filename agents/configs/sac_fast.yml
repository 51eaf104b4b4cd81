# SAC over many envs (issue 31; the FastTD3 / parallel Q-learning recipe): sac_sbx.yml's SBX SAC
# (no gSDE) on 256 envs in one batched simulator (stack: array), two gradient steps of 2048
# transitions per vector step (an update-to-data ratio of 1/128, sac_sbx.yml's is 1/4) and a
# 2e6-transition buffer.
RiserVessel-v0:
  library: sbx
  stack: array
  n_envs: 256
  n_timesteps: !!float 1e9
  wall_budget_s: 600
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  learning_rate: !!float 3e-4
  buffer_size: 2000000
  batch_size: 2048
  learning_starts: 20000
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"
