# agents/configs/ppo_lstm.yml (sb3-contrib RecurrentPPO) with a step budget instead of the wall
# budget and its learning rate annealed linearly from 3e-4 to 0 over the run (rl-zoo3 "lin_"
# schedule; tests/test_learned_recipes.py checks the rest is ppo_lstm.yml's).
RiserVessel-v0:
  n_envs: 16
  n_timesteps: !!float 2e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'gamma': 0.99}"
  frame_stack: 1
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  target_kl: 0.03
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[128], vf=[128]), lstm_hidden_size=128, enable_critic_lstm=True, log_std_init=-1.0)"
