# trg parameters for the skid-steer rover (data/robots/rover.xml): the planner profile that
# matches its body. Same keys as config/default.yaml (the quadruped's); see docs/physics.md for
# the rover and its measured envelope. Lengths in metres.

# --- Table I ------------------------------------------------------------------------------
r_robot: 0.25       # half its width (0.47 m wheel to wheel); the node circle, ellipse semi-minor axis
r_exp: 0.5          # its length (0.50 m wheel front to wheel back); must exceed r_robot
h_max: 0.08         # a bit under the wheel radius (0.10 m), between the highest steps it climbs at
                    # the ends of the friction range (0.065 m at mu = 0.5, 0.095 m at mu = 1.0,
                    # docs/physics.md); with r_robot it also caps an edge's slope at
                    # atan(h_max / r_robot) = 17.7 deg, under the 26 deg it climbs at mu = 0.5
gamma: 0.2          # share of the longitudinal risk in an edge weight, in [0, 1] (eq. 4)
safety_factor: 3.0  # Gamma of eq. 7, >= 0 (1 optimistic, 3 balanced, 10 conservative)

# --- construction knobs the paper leaves open ---------------------------------------------
samples_per_expansion: 12  # samples on the r_exp circle around each reference node
seed: 42                   # fixes every random choice
min_known_fraction: 0.8    # share of a node circle / edge ellipse that must be known
step_check: true           # refuse edges over a neighbouring-cell step >= h_max (see docs)
max_nodes: 5000000         # bound on the graph size

# --- path post-processing -----------------------------------------------------------------
smoothing_window: 5    # moving-average window (odd; 1 = off)
smoothing_step: 0.15   # resampling step before smoothing [m]
