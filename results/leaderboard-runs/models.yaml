# Model notes for the committed leaderboard (docs/results.md, "Model notes"): keyed by the model
# string as the runs record it.
oracle:
  name: oracle (simulator ground truth)
  params: 0
"noisy:sigma=2":
  name: noisy oracle, σ = 2 cm
  params: 0
"python:policies/examples/surface_normal.py:SurfaceNormal":
  name: surface normal (example plugin)
  params: 0
baseline:
  name: ScaleFlow-style baseline (full weights, trained in simulation)
  params: 207490
"baseline:models/scaleflow/weights/closed-loop/weights.npz":
  name: ScaleFlow-style, closed-loop data (not the paper's recipe)
  params: 207490
