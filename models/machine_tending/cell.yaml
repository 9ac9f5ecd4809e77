# A machine-tending cell: a 7-joint arm (the KUKA LBR iiwa 14's kinematics) takes a blank from
# a conveyor and puts it on a fixture behind a machine's open door. Frame: W = the arm's base
# frame, z up. Units: m and rad, except keys ending in _deg (degrees).
arm_model: iiwa_gripper.urdf
environment_model: machine_tending.sdf
tcp_frame: tcp
base_frame: base_link

home_deg: [-20.0, 10.0, 0.0, 100.0, 0.0, 70.0, 0.0]
configurations_deg:
  ready: [-20.0, 30.0, 0.0, 80.0, 0.0, 70.0, 0.0]

# Conservative accelerations (rad/s^2) and the jerks reached in 0.04 s.
acceleration_limits: [3.0, 3.0, 3.5, 3.5, 5.0, 5.0, 5.0]
jerk_limits: [75.0, 75.0, 87.5, 87.5, 125.0, 125.0, 125.0]

# The gripper pointing down: TCP z along -W z.
tool_down_rpy_deg: [180.0, 0.0, 180.0]
planning_margin: 0.01
ik: {nominal_deg: [0.0, 25.0, 0.0, 75.0, 0.0, 80.0, 0.0], seeds: 12, seed_spread: 0.4}

objects:
  blank:   # a machined blank: a block 60 x 40 x 50 mm, gripped across its 40 mm
    shape: box
    size: [0.06, 0.04, 0.05]
    base_to_centre: {xyz: [0.0, 0.0, 0.025]}
    grasp: {xyz: [0.0, 0.0, 0.005]}   # its centre 5 mm beyond the finger tips, its top in the grip

spots:
  conveyor: {low: [0.56, -0.40, 0.25], high: [0.66, -0.10, 0.25]}   # where a blank stands on the belt
  fixture: {low: [0.31, 0.49, 0.23], high: [0.39, 0.54, 0.23]}       # the fixture's top, behind the door

moves:
  - name: pick-approach          # from home to above the blank on the conveyor
    start: {configuration: home}
    goal: {spot: conveyor, offsets: [[0.0, 0.0, 0.05], [0.0, 0.0, 0.06]]}
    standing: [{object: blank, spot: conveyor}]
    teach_points: [[0.40, -0.25, 0.55]]
  - name: load-machine           # the blank carried through the door onto the fixture
    start: {spot: conveyor, offsets: [[0.0, 0.0, 0.05], [0.0, 0.0, 0.06]]}
    goal: {spot: fixture, offsets: [[0.0, 0.0, 0.05], [0.0, 0.0, 0.02]]}
    carried: blank
    teach_points: [[0.50, 0.15, 0.58], [0.38, 0.34, 0.42]]
  - name: retreat                # from above the loaded blank back home
    start: {spot: fixture, offsets: [[0.0, 0.0, 0.05], [0.0, 0.0, 0.06]]}
    goal: {configuration: home}
    standing: [{object: blank, spot: fixture}]
    teach_points: [[0.38, 0.34, 0.45], [0.45, 0.12, 0.56]]
