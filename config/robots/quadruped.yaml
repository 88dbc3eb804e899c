# trg parameters for the quadruped (data/robots/quadruped.xml, Go1-sized): the planner profile
# that matches its body. Same keys and values as config/default.yaml, which are the paper's
# (Table I, a Unitree Go1); see docs/physics.md for the robot, its trot controller and its
# measured envelope. Lengths in metres.

# --- Table I ------------------------------------------------------------------------------
r_robot: 0.3        # half its length (hips 0.38 m apart plus the feet's reach: about 0.6 m
                    # nose to tail at a trot); the node circle, ellipse semi-minor axis
r_exp: 0.6          # node expansion radius (must exceed r_robot)
h_max: 0.16         # the paper's Go1 value (its hips stand 0.28 m high). Our model-based trot
                    # climbs lower steps than that (docs/physics.md has the measured limit), so
                    # travel results on terrain with steps near h_max test the controller, too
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
