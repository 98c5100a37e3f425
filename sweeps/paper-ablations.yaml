# The paper's real-robot ablation axes as evaluation knobs (docs/cli.md, "Perception knobs"),
# one knob at a time against `full` (the reference: every point is compared with it on the same
# seeds). The paper ran its ablations on "open Safe" and "close Drawer", 10 trials each:
# full 9 and 10, without hand-mask augmentation 8 and 6, without query-point sampling 5 and 4.
# The oracle moves whatever points it is given rigidly, so it shrugs most of these off: sweep a
# model, e.g. `flowbench sweep sweeps/paper-ablations.yaml --set run.model=noisy:sigma=2`.
name: paper-ablations
base:
  run: {tasks: [safe-open, drawer-close], trials: 10}
variants:
  - label: full
  # HMA: the robot's points left in the cloud, or only its rim (an eroded hand mask).
  - label: no-hma
    set: {observe.remove_robot: false}
  - label: partly-left-in
    set: {observe.robot_mask.erode_px: 3}
  # QPS: the query points as the N_q nearest to a random anchor near the TCP, not by radius.
  - label: no-qps
    set: {observe.query.mode: anchor_knn}
  # β of w_i = 1/(d_i + β): the paper's 1 (metres: almost uniform) and a sharper 0.01.
  - label: beta=1
    set: {policy.beta: 1}
  - label: beta=0.01
    set: {policy.beta: 0.01}
  - label: radius=0.05
    set: {observe.query.radius_m: 0.05}
  - label: radius=0.15
    set: {observe.query.radius_m: 0.15}
  - label: nq=32
    set: {observe.query.cap: 32}
  - label: nq=256
    set: {observe.query.cap: 256}
  - label: plan_step=1
    set: {policy.plan_step: 1}
  - label: no-5cm-rule
    set: {policy.short_rule: false}
  # The paper's real robot's controller: Deoxys's operational-space law, flowbench's native `osc`
  # (robosuite's OSC is `osc-robosuite`; docs/controllers.md).
  - label: osc
    set: {control.controller: osc}
  # RealSense-like depth noise, σ(z) = depth_noise_m · z²: 2 and 5 mm at 1 m.
  - label: depth-noise=0.002
    set: {observe.depth_noise_m: 0.002}
  - label: depth-noise=0.005
    set: {observe.depth_noise_m: 0.005}
  # FastSAM-like segmentation errors of the robot mask.
  - label: mask-dilate=3
    set: {observe.robot_mask.dilate_px: 3}
  - label: mask-missed-blobs=2
    set: {observe.robot_mask.missed_blobs: 2}
