# The controller study (results/controllers/, docs/controllers.md): the same policies on all of
# the paper's tasks × 10 trials (seed 0), once per engine and controller. `make controllers` runs
# this file four times, `--set run.backend=B --set control.controller=C`, into
# results/controllers/B-C/, so every policy meets the same trials under each controller and the
# runs pair episode by episode across controllers.
name: controllers
base:
  run: {trials: 10, seed: 0}
variants:
  - label: oracle
    set: {run.model: oracle}
  # Unstructured error: Gaussian noise of σ = 2 cm on each predicted position.
  - label: noisy-sigma2
    set: {run.model: "noisy:sigma=2"}
  # Structured error, the kind a learned model makes: every displacement half as long and turned
  # 20° off its direction (the committed 600-step baseline's first safe-open flows moved 24-43 %
  # as far as the oracle's and 21-26° off it).
  - label: noisy-structured
    set: {run.model: "noisy:scale=0.5,bias_deg=20"}
  # The example plugin: rigid motion along the local surface normal, no learning.
  - label: surface-normal
    set: {run.model: "python:policies/examples/surface_normal.py:SurfaceNormal"}
  # The learned baseline's committed full weights (docs/baseline.md).
  - label: baseline
    set: {run.model: baseline}
