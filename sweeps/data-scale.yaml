# Success against data scale (results/data-scale/, `make data-scale`): the learned baseline's full
# recipe trained on nested subsets of the reference dataset's 8,064 training clips (all of them,
# the first 2,016 and the first 504: 1, 1/4 and 1/16), at the same 10,000-step budget and seed,
# each on the main benchmark (all 18 tasks × 10 trials, MuJoCo, seed 0). The label is the number
# of training clips; all of them (the committed full weights) is the reference the others are
# compared with.
name: data-scale
variants:
  - label: clips=8064
    set: {run.model: "baseline:models/scaleflow/weights/full/weights.npz"}
  - label: clips=2016
    set: {run.model: "baseline:models/scaleflow/weights/data-scale/clips-2016/weights.npz"}
  - label: clips=504
    set: {run.model: "baseline:models/scaleflow/weights/data-scale/clips-504/weights.npz"}
