"""ScaleFlow-style flow model: flowbench's first learned baseline (docs/baseline.md).

The network is written once (``network.py``) over an array module, so numpy runs it at inference
with no training framework installed, and JAX trains the very same function (``train/``).
"""
