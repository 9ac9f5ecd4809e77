# example-robot-data's UR10 as its description package ships it (STL collision meshes, package://
# URIs) in a scene of its own. Only this file and scene.sdf are written for it. The test that
# uses it sets package_map.example-robot-data to the installed package's share folder.
arm_model: package://example-robot-data/robots/ur_description/urdf/ur10_robot.urdf
environment_model: scene.sdf
package_map: {example-robot-data: EXAMPLE_ROBOT_DATA}
tcp_frame: tool0
base_frame: base_link
home_deg: [0.0, -90.0, 90.0, -90.0, -90.0, 0.0]
configurations_deg:
  ready: [-60.0, -70.0, 100.0, -120.0, -90.0, 0.0]
acceleration_limits: [2.0, 2.0, 3.0, 4.0, 4.0, 4.0]
tool_down_rpy_deg: [180.0, 0.0, -90.0]   # as at home: wrist 3 near 0
ik: {nominal_deg: [0.0, -90.0, 90.0, -90.0, -90.0, 0.0]}   # the posture the numeric IK is pulled to: wrist down
spots:
  over_table: {low: [0.65, -0.30, 0.50], high: [0.85, 0.20, 0.50]}
moves:
  - name: home-to-ready
    start: {configuration: home}
    goal: {configuration: ready}
    teach_points: [[0.65, -0.30, 0.75]]
  - name: ready-to-table
    start: {configuration: ready}
    goal: {spot: over_table}
    teach_points: [[0.65, -0.25, 0.70]]
  - name: table-to-home
    start: {spot: over_table}
    goal: {configuration: home}
    teach_points: [[0.60, 0.10, 0.80]]
