# The massively parallel teacher (issue 31): ppo_teacher.yml's privileged observation (omega, the
# fault state, omega_d * obs; training only) on 1024 envs in one batched simulator (stack: array),
# short rollouts (16 steps: 16384 samples an update), 4 minibatches of 4096, 3 epochs, ReLU, a
# 4-frame stack (the direction is in the input: a short history suffices)
# (the rsl_rl / Rudin et al. 2021 recipe). Its RMA agent runs it on a learned sign estimate
# (riser-gym train-sign --base RUN/best).
RiserVessel-v0:
  stack: array
  n_envs: 1024
  n_timesteps: !!float 1e9
  wall_budget_s: 1200
  privileged: true
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 4
  n_steps: 16
  batch_size: 4096
  n_epochs: 3
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 5e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 1.0
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), activation_fn=nn.ReLU, log_std_init=-1.0)"
