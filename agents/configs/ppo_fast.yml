# ppo.yml's end-to-end PPO (no privileged input, the direction drawn per episode) on the
# massively parallel recipe of ppo_teacher_fast.yml (issue 31): 1024 envs in one batched simulator
# (stack: array), 16-step rollouts, 4 minibatches of 4096, 4 epochs, ReLU, [64, 64] networks.
RiserVessel-v0:
  stack: array
  n_envs: 1024
  n_timesteps: !!float 1e9
  wall_budget_s: 900
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  n_steps: 16
  batch_size: 4096
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 5e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.ReLU, log_std_init=-1.0)"
