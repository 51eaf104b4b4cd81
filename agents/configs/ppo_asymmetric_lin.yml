# agents/configs/ppo_lin.yml with an asymmetric actor-critic (agents/asymmetric.py): the critic
# sees omega and the fault state (the privileged observation of ppo_teacher_lin.yml), the actor
# only the plain observation (tests/test_learned_recipes.py checks the rest is ppo_lin.yml's).
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 4e6
  policy: 'AsymmetricActorCriticPolicy'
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
