# The teacher of the teacher-student recipe (agents/training/distill.py): ppo.yml's PPO at the common
# wall-clock budget, whose observation also holds omega, the fault state and the products
# omega_d * obs (privileged: true, agents/policy/vec_env.py::PrivilegedObs; training only).
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 1e9
  wall_budget_s: 300
  privileged: true
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 8
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.0)"
