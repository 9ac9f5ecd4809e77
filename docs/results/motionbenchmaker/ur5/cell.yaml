# Imported by `cell-import mbm --robot ur5 --out /work/scratch/mbm-ur53`: MotionBenchMaker's ur5 problems from vamp_planner-0.6.4.tar.gz (table_pick, table_under_pick, box, bookshelf_small, bookshelf_tall, bookshelf_thin, cage).
# Licence of the data and models: the problems and the archive Apache-2.0 (VAMP, KavrakiLab); the robot models BSD-3-Clause (robowflex_resources); the scenarios BSD-3-Clause (motion_bench_maker's configs, KavrakiLab).
# The robot's root link offset_link is W; units m and rad, except keys ending in _deg.
# A problem is valid when its start and goal are free of contact (the benchmark's validity); the planners
# keep planning_margin elsewhere, and near an end closer than that, half the end's own clearance.
arm_model: robot/ur5.urdf
environment_model: scene.sdf
tcp_frame: ee_link
base_frame: offset_link
home_deg:
- 0.0
- -89.954374
- 0.0
- -89.954374
- 0.0
- 0.0
acceleration_limits:
- 3.0
- 3.0
- 3.0
- 3.0
- 3.0
- 3.0
tool_down_rpy_deg:
- 180.0
- 0.0
- 0.0
planning_margin: 0.002
planning_self_margin: 0.001
moves:
- name: table_pick
  tasks: published
  reward_route: straight
- name: table_under_pick
  tasks: published
  reward_route: straight
- name: box
  tasks: published
  reward_route: straight
- name: bookshelf_small
  tasks: published
  reward_route: straight
- name: bookshelf_tall
  tasks: published
  reward_route: straight
- name: bookshelf_thin
  tasks: published
  reward_route: straight
- name: cage
  tasks: published
  reward_route: straight
