# The committed leaderboard's runs (results/leaderboard.md and .html): five models on the main
# benchmark (all 18 tasks × 10 trials, MuJoCo, seed 0), evaluated identically, so they rank in one
# group. Regenerate with `make leaderboard`.
name: leaderboard
variants:
  - label: oracle
    set: {run.model: oracle}
  # The oracle behind the `noisy` flow error model: Gaussian noise of σ = 2 cm on each predicted
  # position (docs/models.md, the `noisy` error model).
  - label: noisy-sigma2
    set: {run.model: "noisy:sigma=2"}
  # The example plugin: rigid motion along the local surface normal, no learning.
  - label: surface-normal
    set: {run.model: "python:policies/examples/surface_normal.py:SurfaceNormal"}
  # The learned baseline (docs/baseline.md): the ScaleFlow-style model trained on the simulator's
  # clips, the committed full weights.
  - label: baseline
    set: {run.model: baseline}
  # Not the paper's recipe (docs/baseline.md, "a second recipe"): the same model, augmentations,
  # budget and seed, trained on clips that look like the closed loop's observations (the Panda
  # cut out by the evaluation's robot mask, candidates from the query ball around the gripper).
  - label: closed-loop-recipe
    set: {run.model: "baseline:models/scaleflow/weights/closed-loop/weights.npz"}
