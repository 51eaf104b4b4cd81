# agents/configs/sac.yml trained with SBX's JAX SAC (library: sbx; pip install -e ".[sbx]"):
# the same hyperparameters without gSDE, which SBX's SAC does not have (use_sde, sde_sample_freq
# and log_std_init, which sets gSDE's noise only, left out). The saved agent is an SB3 torch
# policy (agents/sbx_sac.py). tests/test_sbx_sac.py checks the rest is sac.yml's.
RiserVessel-v0:
  library: sbx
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
