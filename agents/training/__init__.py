"""Training: run configuration, the train pipeline and its callbacks, the resume state, SBX,
distillation into a student and the sign estimator."""
