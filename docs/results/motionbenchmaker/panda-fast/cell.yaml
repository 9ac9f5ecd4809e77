# Imported by `cell-import mbm --robot panda --out /work/scratch/mbm-panda3`: MotionBenchMaker's panda problems from vamp_planner-0.6.4.tar.gz (table_pick, table_under_pick, box, bookshelf_small, bookshelf_tall, bookshelf_thin, cage).
# Licence of the data and models: the problems and the archive Apache-2.0 (VAMP, KavrakiLab); the robot models BSD-3-Clause (robowflex_resources); the scenarios BSD-3-Clause (motion_bench_maker's configs, KavrakiLab).
# The robot's root link panda_link0 is W; units m and rad, except keys ending in _deg.
# A problem is valid when its start and goal are free of contact (the benchmark's validity); the planners
# keep planning_margin elsewhere, and near an end closer than that, half the end's own clearance.
arm_model: robot/panda.urdf
environment_model: scene.sdf
tcp_frame: panda_link8
base_frame: panda_link0
home_deg:
- 0.0
- -44.977187
- 0.0
- -134.988857
- 0.0
- 90.01167
- 44.977187
acceleration_limits:
- 15.0
- 7.5
- 10.0
- 12.5
- 15.0
- 20.0
- 20.0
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
