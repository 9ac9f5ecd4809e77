# A revolute base with a radial slide (prismatic joint): the certificate's motion bounds must
# hold when the slide runs out. Units: m, rad, degrees in the _deg keys.
arm_model: slide_arm.urdf
environment_model: scene.sdf
tcp_frame: tip
base_frame: base_link
home_deg: [0.0, 0.0]          # the slide's entry is its position in m (a prismatic joint's entry in a _deg list)
configurations_deg:
  out: [90.0, 0.0]
acceleration_limits: [2.0, 1.0]
tool_down_rpy_deg: [180.0, 0.0, 0.0]
moves:
  - name: turn
    start: {configuration: home}
    goal: {configuration: out}
