# flowbench's global config: every knob that is not per task (those are in tasks.yaml).
# Override with --config FILE (merged over this) and --set key.path=value. Each run writes the
# resolved tree to DIR/config.json and its hash to summary.json.
run:
  backend: mujoco
  model: oracle
  trials: 10
  seed: 0
  tasks_file: tasks.yaml
  # The task ids to run, in order (--tasks a,b); null: every task in tasks_file.
  tasks: null
  # Per-episode wall-clock limit (label timeout_wall): checked between policy steps, and a worker
  # that has not answered shortly after it is killed by its supervisor.
  wall_timeout_s: 600
  # Write each policy step's query points and acted-on flow to DIR/flows.jsonl.
  record_flows: false
  # Rollout videos in DIR/videos/<task>-t<trial>.gif (--videos): none, failures (each failed
  # episode is re-run with frame capture, so successes cost nothing) or all.
  videos: none
  # Where the episodes run (--executor): local worker processes (--jobs N), or ray: one task per
  # episode on a Ray cluster (docs/cluster.md). With ray_address (--ray-address
  # HOST:PORT; null: RAY_ADDRESS, else the cluster started on this machine). Neither is recorded
  # in config.json: they change where episodes run, never what they give.
  executor: local
  ray_address: null
  # A local worker whose resident memory is over this many MB after an episode is replaced
  # before its next one (the episode stands; the run's last line counts the replacements);
  # null: no ceiling. Like executor, never recorded: a worker's history never changes an episode.
  max_worker_rss_mb: null
camera:
  # The paper's D455 (appendix): a ROS camera_link pose in panda_link0, (w, x, y, z).
  position_m: [-0.265, 0.260, 1.095]
  quat_wxyz: [0.911, -0.015, 0.410, -0.032]
  width: 640
  height: 360
  fovy_deg: 56.2
observe:
  voxel_m: 0.01
  max_points: 2048
  min_depth_m: 0.1
  max_depth_m: 3.0
  # The workspace crop, in the robot base frame: the table top in front of the robot and what
  # stands on it (the floor and the room are not part of the scene).
  workspace_m: [[0.0, 1.1], [-0.6, 0.6], [-0.01, 0.8]]
  # Leave the robot's points out of the cloud (the paper's hand-mask setting).
  remove_robot: true
  # Segmentation errors of that robot mask (FastSAM-like), in pixels; all 0 = the perfect mask.
  # erode_px leaves the robot's rim in the cloud, dilate_px also removes the scene next to it,
  # missed_blobs leaves that many seeded 6 px discs of robot pixels in. No effect without
  # remove_robot.
  robot_mask: {erode_px: 0, dilate_px: 0, missed_blobs: 0}
  # RealSense-like depth noise on each pixel before back-projection: sigma(z) = depth_noise_m * z^2
  # (z in metres), so the value is the sigma at 1 m. 0 = exact depth.
  depth_noise_m: 0.0
  # Query points: radius = the <= cap nearest the TCP within radius_m (the official code);
  # anchor_knn = the cap nearest a seeded anchor drawn uniformly within radius_m of the TCP (the
  # paper's QPS). source: scene = any non-robot scene point (the paper: no object segmentation);
  # object = only the instructed object's points, from ground-truth segmentation (easier, not the
  # paper's setting). Either way no candidate within radius_m of the TCP is no_query_points.
  query: {radius_m: 0.10, cap: 128, mode: radius, source: scene}
  # Three steps in a row without query points end the episode (no_query_points).
  max_empty_queries: 3
flow:
  horizon: 3
  # With M samples from a model: longest (the official code: the largest mean path length) or mean.
  sample_select: longest
  # A model server (or a sealed plugin) must answer each request within this time, else the
  # episode is a model_error.
  server_timeout_s: 30
  # A model server that cannot be reached (killed, restarting: the connection refused, reset or
  # closed mid-answer) has each request retried for up to this long, then the episode is a
  # model_error saying so; 0 retries nothing. A server back within it loses no episode.
  server_retry_s: 10
  # A sealed plugin's process that grows past this resident memory (MB) is killed: that
  # prediction is a model_error, and the process restarts for the next episode.
  sealed_memory_mb: 8192
  # Where a python: plugin runs: process (sealed in a child process of its worker; it sees only
  # its inputs) or in_process (in the worker's interpreter beside the simulator, for debugging;
  # recorded as model_in_process in summary.json).
  isolation: process
  # The Python a sealed plugin runs in (--sealed-python): your own environment's, which needs
  # numpy and nothing of flowbench's (docs/models.md); null: flowbench's venv. A relative path is
  # from this file's folder (the current folder for --set). Like run.executor, never recorded.
  sealed_python: null
policy:
  beta: 0.1
  plan_step: 3
  short_rule: true
  short_rule_min_m: 0.005
  short_rule_target_m: 0.05
control:
  # osc: Ruckig Cartesian segments tracked by flowbench's operational-space law (Deoxys's
  # OSC_POSE, the paper's real robot's controller, both engines). joint: Pinocchio IK per
  # waypoint, Ruckig joint segments, joint impedance + the engine's bias forces (the default
  # before the controller study, results/controllers/). osc-robosuite: the same Cartesian
  # segments tracked by robosuite's own operational-space controller (MuJoCo only).
  # docs/controllers.md.
  controller: osc
  # Validated but not read yet: both engines step at the 2 ms of robosuite's world.
  physics_dt_s: 0.002
  control_hz: 20
  settle_s: 0.2
  # Fraction of Franka's published velocity, acceleration and jerk limits (docs/conventions.md).
  limit_scale: 0.2
  kp: [600, 600, 600, 600, 250, 150, 50]
  kd: [50, 50, 50, 50, 30, 25, 15]
  ik:
    tol_m: 0.001
    tol_deg: 0.5
    max_iters: 200
    damping: 0.0001
    # Three failed IK solves in an episode end it (ik_failure).
    max_failures: 3
  grasp:
    # ideal_path: keep the IK seed whose solutions stay feasible along the whole ideal motion, with
    # the best joint margin; nearest: the solution nearest the home configuration.
    config_search: ideal_path
    seeds: 16
    # ideal_path draws more seeds, up to max_seeds, while the best configuration so far has the
    # arm in the camera's line of sight to the gripper (the query points would be hidden).
    max_seeds: 48
  # The osc controller's gains, recorded in config.json only when it runs: Deoxys's
  # osc-pose-controller.yml stiffnesses (1/s², times the task-space inertia; damped at 2√kp) and
  # residual mass on the wrist's diagonal, robosuite's nullspace posture stiffness, and the whole
  # task-space inertia rather than Deoxys's decoupled position and orientation.
  osc:
    kp_translation: 150
    kp_rotation: 250
    residual_mass: [0, 0, 0, 0, 0.1, 0.5, 0.5]
    posture_kp: 10
    decoupled: false
video:
  # flowbench render and run.videos: an animated GIF seen from a fixed viewer camera (MuJoCo only).
  # At most 640x480 (MuJoCo's offscreen buffer); the overlay's lines and dots grow with the
  # height (harness/video/draw.rs), so they stay legible.
  width: 640
  height: 480
  # Frames per second of simulated time, captured during plan execution and settling.
  fps: 10
  # Draw the query points, the predicted flow (yellow → red along the horizon) and the planned TCP
  # path (white, an RGB axis triad per waypoint) into every frame.
  overlay: true
  camera:
    # Third person, front right of the robot, seeing the arm and the objects on the table (base frame, z up).
    position_m: [1.25, -0.8, 0.75]
    look_at_m: [0.45, 0.05, 0.25]
    fovy_deg: 45
sim:
  # MuJoCo's options in a scene with a cloth (clothes-fold: 363 cloth DoFs, 320 edge constraints);
  # the rigid scenes keep robosuite's (Newton, 2 ms) whatever these say, and SAPIEN has no cloth.
  # Recorded in config.json only when they differ from these defaults, the step every committed
  # fold ran with. docs/perf.md ("The cloth's physics step") measures the others side by side.
  cloth:
    # cg, newton or pgs, with its iteration cap and tolerance, and the line search's.
    solver: cg
    iterations: 100
    tolerance: 1.0e-8
    ls_iterations: 50
    ls_tolerance: 0.01
    # elliptic or pyramidal friction cones; impratio (>= 1) is elliptic cones' friction-to-normal
    # impedance ratio (robosuite's world: 20).
    cone: elliptic
    impratio: 20
    # MuJoCo's noslip pass after the solve (0: none), and warm starts from the last step's forces.
    noslip_iterations: 0
    warmstart: true
    # The physics step of a cloth scene (at most 0.01 s); the controller runs at every step.
    timestep_s: 0.002
