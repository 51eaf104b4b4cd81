# The student of the teacher-student recipe (agents/training/distill.py): DAgger on the teacher's actions.
# history: frames of the plain observation it sees; budget_s: seconds of rollouts and regression
# (evaluations not counted); grad_steps: Adam steps per round on the aggregated data;
# eval_episodes: as riser-gym train's evaluations (the same episodes as its teacher's);
# teacher_checkpoint: best (the teacher run's best periodic evaluation) or final.
student:
  history: 16
  budget_s: 120
  n_envs: 16
  net_arch: [256, 256]
  learning_rate: !!float 1e-3
  grad_steps: 1500
  batch_size: 1024
  eval_episodes: 2
  teacher_checkpoint: best
