# agents/configs/student_long.yml reading the teacher folder itself (teacher_checkpoint: final), for
# the shipped teachers agents/models/ppo_teacher_long_seed<S>: each is its run's best/ checkpoint
# (tests/test_learned_recipes.py checks the rest is student_long.yml's).
student:
  history: 32
  budget_s: 480
  n_envs: 16
  net_arch: [256, 256]
  learning_rate: !!float 1e-3
  grad_steps: 1500
  batch_size: 1024
  eval_episodes: 2
  teacher_checkpoint: final
