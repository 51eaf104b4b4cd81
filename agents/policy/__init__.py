"""Trained agents at run time: the model format (safetensors + JSON), loading, and the architectures
an agent needs to act (frame stack, normalisation, sign lift, equivariant and asymmetric policies).
Nothing here imports training, the benchmark or the studies."""
