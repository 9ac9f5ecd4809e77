# MotionBenchMaker's Panda bookshelf_small scenario (Chamzas et al., RA-L 2022), transcribed from its
# repository's configs (KavrakiLab/motion_bench_maker, BSD-3-Clause): the scene (configs/scenes/bookshelf/scene_small.yaml),
# its variation (configs/scenes/bookshelf/variation_small.yaml), the problem's base offset, the goal query's offset
# composed with the problem's ee_offset (grasp = query offset * ee_offset^-1: the TCP, panda_link8,
# in the target's frame), the robot's start state. Read by planning.scenarios (units m, rad).
objects:
- name: Can1
  shape: cylinder
  size: [0.03, 0.14]
  xyz: [0.9, 0.0, 1.08]
  rpy: [0.0, -0.0, 0.0]
- name: Can2
  shape: cylinder
  size: [0.03, 0.14]
  xyz: [0.7, 0.0, 1.08]
  rpy: [0.0, -0.0, 0.0]
- name: Can3
  shape: cylinder
  size: [0.03, 0.14]
  xyz: [0.5, 0.0, 1.08]
  rpy: [0.0, -0.0, 0.0]
- name: shelf_bottom
  shape: box
  size: [1.2, 1.0, 0.04]
  xyz: [1.0, 0.0, 1.0]
  rpy: [0.0, -0.0, 0.0]
- name: side_left
  shape: box
  size: [1.2, 0.04, 0.34]
  xyz: [1.0, -0.5, 1.15]
  rpy: [0.0, -0.0, 0.0]
- name: side_right
  shape: box
  size: [1.2, 0.04, 0.34]
  xyz: [1.0, 0.5, 1.15]
  rpy: [0.0, -0.0, 0.0]
- name: shelf_top
  shape: box
  size: [1.2, 1.0, 0.04]
  xyz: [1.0, 0.0, 1.3]
  rpy: [0.0, -0.0, 0.0]
offset:
  xyz: [0.2, 0.0, -0.7]
  rpy: [0.0, -0.0, 0.0]
world_variation:
  xyz: [0.1, 0.1, 0.4]
  rpy: [0.0, 0.0, 1.57]
object_variations:
- names: [Can1, Can2, Can3]
  xyz: [0.0, 0.45, 0.0]
  rpy: [0.0, 0.0, 0.0]
targets: [Can1, Can2, Can3]
grasp:
  xyz: [-0.12, 0.0, 0.05]
  rpy: [1.570796, 0.784043, 1.570796]
start_deg: [0.0, -44.977187, 0.0, -134.988857, 0.0, 90.01167, 44.977187]
