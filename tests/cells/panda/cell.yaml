# example-robot-data's Panda as its description package ships it (STL collision meshes, package://
# URIs, two prismatic fingers) in a scene of its own. Only this file and scene.sdf are written for
# it. The test that uses it sets package_map.example-robot-data to the installed package's folder.
arm_model: package://example-robot-data/robots/panda_description/urdf/panda.urdf
environment_model: scene.sdf
package_map: {example-robot-data: EXAMPLE_ROBOT_DATA}
fixed_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}   # the fingers held 2 cm open (m)
tcp_frame: panda_hand_tcp
base_frame: panda_link0
home_deg: [0.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]
configurations_deg:
  ready: [40.0, 0.0, 0.0, -100.0, 0.0, 100.0, 45.0]
acceleration_limits: [5.0, 5.0, 5.0, 5.0, 8.0, 8.0, 8.0]
tool_down_rpy_deg: [180.0, 0.0, 0.0]
ik: {nominal_deg: [0.0, 10.0, 0.0, -110.0, 0.0, 120.0, 45.0], seeds: 12, seed_spread: 0.5}
spots:
  over_table: {low: [0.50, -0.20, 0.40], high: [0.65, 0.20, 0.40]}
moves:
  - name: home-to-ready
    start: {configuration: home}
    goal: {configuration: ready}
    teach_points: [[0.35, 0.25, 0.55]]
  - name: ready-to-table
    start: {configuration: ready}
    goal: {spot: over_table}
    teach_points: [[0.45, 0.15, 0.55], [0.55, 0.00, 0.48]]
  - name: table-to-home
    start: {spot: over_table}
    goal: {configuration: home}
    teach_points: [[0.45, 0.00, 0.60]]
