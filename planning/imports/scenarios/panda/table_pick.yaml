# MotionBenchMaker's Panda table_pick scenario (Chamzas et al., RA-L 2022), transcribed from its
# repository's configs (KavrakiLab/motion_bench_maker, BSD-3-Clause): the scene (configs/scenes/table/scene_table.yaml),
# its variation (configs/scenes/table/variation_table.yaml), the problem's base offset, the goal query's offset
# composed with the problem's ee_offset (grasp = query offset * ee_offset^-1: the TCP, panda_link8,
# in the target's frame), the robot's start state. Read by planning.scenarios (units m, rad).
objects:
- name: Can1
  shape: cylinder
  size: [0.03, 0.12]
  xyz: [0.85, 0.0, 0.8]
  rpy: [0.0, -0.0, 0.0]
- name: Cube
  shape: box
  size: [0.25, 0.25, 0.25]
  xyz: [0.75, 0.4, 0.85]
  rpy: [0.0, -0.0, 0.0]
- name: table_leg_left_back
  shape: box
  size: [0.05, 0.05, 0.7]
  xyz: [1.5, 0.85, 0.35]
  rpy: [0.0, -0.0, 0.0]
- name: table_leg_left_front
  shape: box
  size: [0.05, 0.05, 0.7]
  xyz: [0.6, 0.85, 0.35]
  rpy: [0.0, -0.0, 0.0]
- name: table_leg_right_back
  shape: box
  size: [0.05, 0.05, 0.7]
  xyz: [1.5, -0.85, 0.35]
  rpy: [0.0, -0.0, 0.0]
- name: table_leg_right_front
  shape: box
  size: [0.05, 0.05, 0.7]
  xyz: [0.6, -0.85, 0.35]
  rpy: [0.0, -0.0, 0.0]
- name: table_top
  shape: box
  size: [1.2, 2.0, 0.04]
  xyz: [1.05, 0.0, 0.7]
  rpy: [0.0, -0.0, 0.0]
- name: Object1
  shape: cylinder
  size: [0.05, 0.35]
  xyz: [1.35, 0.0, 0.85]
  rpy: [0.0, -0.0, 0.0]
- name: Object2
  shape: box
  size: [0.2, 0.02, 0.4]
  xyz: [1.05, -0.2, 0.9]
  rpy: [0.0, -0.0, 0.0]
- name: Object3
  shape: box
  size: [0.02, 0.2, 0.4]
  xyz: [0.65, 0.2, 0.9]
  rpy: [0.0, -0.0, 0.0]
- name: Object4
  shape: box
  size: [0.2, 0.05, 0.35]
  xyz: [0.65, -0.2, 0.9]
  rpy: [0.0, -0.0, 0.0]
- name: Object5
  shape: box
  size: [0.2, 0.05, 0.35]
  xyz: [1.05, 0.2, 0.9]
  rpy: [0.0, -0.0, 0.0]
offset:
  xyz: [0.1, 0.1, -0.5]
  rpy: [0.0, -0.0, 0.0]
world_variation:
  xyz: [0.1, 0.1, 0.1]
  rpy: [0.0, 0.0, 1.57]
object_variations:
- names: [Can1]
  xyz: [0.05, 0.05, 0.0]
  rpy: [0.0, 0.0, 0.0]
- names: [Object1, Object2, Object3, Object4, Object5, Cube]
  xyz: [0.1, 0.1, 0.0]
  rpy: [0.0, 0.0, 1.57]
targets: [Can1]
grasp:
  xyz: [-0.12, 0.0, 0.025]
  rpy: [1.570796, 0.784043, 1.570796]
start_deg: [0.0, -44.977187, 0.0, -134.988857, 0.0, 90.01167, 44.977187]
