# Named data of the textile cell. Frame: W (world) = the arm's DH base frame, z up.
# Units: metres and radians, except keys ending in _deg (degrees, converted on load).
arm_model: ur5_claw.urdf
environment_model: textile_cell.sdf
tcp_frame: tcp
base_frame: base_link

# Home configuration A: the arm parked upright behind the overhead beam.
home_deg: [150.0, -100.0, 35.0, -100.0, -90.0, 0.0]

# Joint acceleration limits (rad/s^2). The UR5 datasheet gives none; these are the cell's
# conservative choice: about 0.5 g at the TCP for the big joints, snappier wrists.
acceleration_limits: [4.0, 4.0, 4.0, 8.0, 8.0, 8.0]

# Joint jerk limits (rad/s^3) for jerk-limited timing (`plan-compare --timing ruckig`): the
# acceleration limit is reached from zero in 0.04 s. (With 40/80, a 0.1 s ramp, the smoothed
# segment-2 motions took 2.2x TOPP-RA's time; with these, 1.5x, 2 mrad off the path.)
jerk_limits: [100.0, 100.0, 100.0, 200.0, 200.0, 200.0]

# Tool pointing down: roll-pitch-yaw (extrinsic X-Y-Z) of the TCP frame in W. With yaw 90 deg
# the claw's fingers lie along W's y axis and the wrist is in its natural UR pose.
tool_down_rpy_deg: [180.0, 0.0, 90.0]

bobbin:
  radius: 0.04          # outer radius (m); collision geometry is the solid envelope
  height: 0.12          # m
  bore_radius: 0.02     # m, drawn in the viewer; the fingers (16 mm half-width) fit inside
  grip_depth: 0.04      # how deep the claw tip sits in the bore when held, from the top (m)

# Region 1: where the bobbin's base centre may lie on the table (axis-aligned box in W).
region_1: {low: [-0.60, -0.45, 0.0], high: [-0.40, -0.20, 0.0]}
# Region 2: where the bobbin's base centre is placed on the platform.
region_2: {low: [-0.55, 0.40, 0.15], high: [-0.35, 0.58, 0.15]}

# B: TCP this far above the top of the bobbin on the table (segment 1 goal, segment 2 start).
approach_height_b: 0.05
# C: held bobbin's base this far above the placing spot (segment 2 goal).
approach_height_c: 0.05
# Segment 3 starts after the release, with the TCP this far above the placed bobbin's top.
retreat_height_c: 0.05

# Searching planners (OMPL's) treat the arm and a held bobbin as touching the environment when
# closer than this (m); the harness's shortcutter, which checks its edges four times as finely,
# keeps a quarter of it. Edges are checked at sampled configurations: one that only keeps clear
# at the samples can graze an obstacle between them (AORRTC's shortest paths around the beam
# did, 3 mm median clearance). Between samples 0.02 rad apart no point of the arm moves more
# than about 10 mm. Every task's start and goal keep at least 28 mm. The trajectory's final
# re-check uses no margin.
planning_margin: 0.01

# Teach points: Cartesian via positions (W, m) a cell engineer would teach for a spline move,
# tool down. The spline baseline goes start -> IK(teach points) -> goal.
teach_points:
  1: [[-0.10, -0.30, 0.60], [-0.40, -0.30, 0.40]]
  2: [[-0.45, -0.25, 0.42], [-0.42, 0.30, 0.45]]
  3: [[-0.40, 0.30, 0.55], [-0.30, 0.10, 0.65]]  # [-0.10, 0.30, 0.70] had no tool-down IK at all
