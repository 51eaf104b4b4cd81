# agents/configs/ppo_teacher_lin.yml over 8e6 steps (the budget of ppo_known_lin.yml, whose curve flattened);
# tests/test_learned_recipes.py checks the rest is ppo_teacher_lin.yml's.
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 8e6
  privileged: true
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.0)"
