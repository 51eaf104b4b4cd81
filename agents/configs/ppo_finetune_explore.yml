# agents/configs/ppo_finetune_slow.yml with PPO's KL stop off (target_kl unset) and the loaded
# agent's action noise reset to the log std it started from (init_log_std = log_std_init = -1), for a
# run started from a known-direction agent's weights (riser-gym train --init-from);
# tests/test_learned_recipes.py checks the rest is ppo_finetune_slow.yml's.
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_1e-4
  clip_range: 0.2
  target_kl: null
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.0)"
  init_log_std: -1.0
