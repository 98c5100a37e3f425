# The paper's real-robot ablation of its training augmentations, reproduced in simulation
# (`make ablation`; results/sim-vs-real/): the learned baseline's four training variants, same
# data, budget and seed (make train), on the paper's two ablation tasks × 30 trials, MuJoCo,
# seed 0, so every variant meets the same 30 scenes and the variants pair trial by trial.
name: ablation
base:
  run: {backend: mujoco, seed: 0, trials: 30, tasks: [safe-open, drawer-close]}
variants:
  - label: full
    set: {run.model: "baseline:models/scaleflow/weights/full/weights.npz"}
  - label: no-rebalance
    set: {run.model: "baseline:models/scaleflow/weights/no-rebalance/weights.npz"}
  - label: no-hma
    set: {run.model: "baseline:models/scaleflow/weights/no-hma/weights.npz"}
  - label: no-qps
    set: {run.model: "baseline:models/scaleflow/weights/no-qps/weights.npz"}
