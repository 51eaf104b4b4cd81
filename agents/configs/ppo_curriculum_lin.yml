# agents/configs/ppo_lin.yml with a curriculum in the direction: the training episodes draw each
# omega_d = -1 with a probability going linearly from 0 to 0.5 over the first half of the steps
# (then 0.5, the benchmark's draw); the evaluations draw it with 0.5 throughout
# (tests/test_learned_recipes.py checks the rest is ppo_lin.yml's).
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 4e6
  omega_curriculum: [0.0, 0.5, 0.5]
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
