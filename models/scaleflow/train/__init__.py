"""Training the ScaleFlow baseline with JAX on the CPU (``make train``; docs/baseline.md)."""
