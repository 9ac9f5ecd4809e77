"""The stages every planner's joint path goes through, the same for all: the shortcut, TOPP-RA
timing (and Ruckig smoothing), the collision certificate with its motion and distance bounds,
and the metrics of the timed motion."""
