# expect: tasks[0].budget.steps: 
# A copy of valid-minimal.yaml with one fault: wrong type.
version: 1

scenes:
  - id: office
    description: An office desk with a safe.
    table_rgb: [0.45, 0.33, 0.22]
    floor_rgb: [0.25, 0.27, 0.32]
    color_jitter: 0.06
    distractors: [0, 2]

objects:
  - id: safe
    name: Safe
    rgb: [0.30, 0.32, 0.35]
    builder:
      kind: hinged_door
      size_m: [0.28, 0.30, 0.26]
      wall_m: 0.015
      hinge_side: right
      door_mass_kg: 1.0
      limit_deg: [0, 110]
      damping: 0.5
      frictionloss: 0.3
      handle: {length_m: 0.10, radius_m: 0.008, standoff_m: 0.05, from_free_edge_m: 0.07, from_top_m: 0.035}

tasks:
  - id: safe-open
    instruction: open Safe
    object: safe
    scene: office
    action: open
    grasp: handle_closed
    initial: {joint_deg: [0, 8]}
    pose: {x_m: [0.66, 0.72], y_m: [-0.10, 0.0], yaw_deg: [-8, 8]}
    motion: {kind: rotate, step_deg: 8}
    success: {kind: revolute_open, min_deg: 80}
    budget: {steps: many, sim_time_s: 60}
