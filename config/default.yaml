# trg parameters: the defaults, with the paper's names (Table I of TRG-planner, RA-L 2025).
# Lengths in metres. Every key is optional; unknown keys are reported and ignored.

# --- Table I ------------------------------------------------------------------------------
r_robot: 0.3        # radius of the robot's inscribed circle (node circle, ellipse semi-minor axis)
r_exp: 0.6          # node expansion radius (must exceed r_robot)
h_max: 0.16         # largest height difference the robot overcomes
gamma: 0.2          # share of the longitudinal risk in an edge weight, in [0, 1] (eq. 4)
safety_factor: 3.0  # Gamma of eq. 7, >= 0 (1 optimistic, 3 balanced, 10 conservative); "Gamma" also works

# --- construction knobs the paper leaves open ---------------------------------------------
samples_per_expansion: 12  # samples on the r_exp circle around each reference node
seed: 42                   # fixes every random choice
min_known_fraction: 0.8    # share of a node circle / edge ellipse that must be known
footprint_on_map: true     # node circles and edge ellipses lie wholly on the map (its edge is not ground)
step_check: true           # refuse edges over a neighbouring-cell step >= h_max (see docs)
max_nodes: 5000000         # bound on the graph size

# --- path post-processing -----------------------------------------------------------------
smoothing_window: 5    # moving-average window (odd; 1 = off)
smoothing_step: 0.15   # resampling step before smoothing [m]
