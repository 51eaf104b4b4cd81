"""numba kernels of the riser-vessel model (no gymnasium in here)."""
