# Only the diagonal of the estimated interaction matrix (for comparison with "full").
# Lengths are fractions of the scene's working distance (camera-to-surface distance).
gain: 0.3
interaction: diagonal
probe_translation: 0.04      # finite-difference step for L
probe_rotation_deg: 3.0
max_translation: 0.05        # twist saturation per control period (one common factor)
max_rotation_deg: 4.0
normalise_rows: true        # arms (fewer motions than moments): weigh each moment by its row of L
tolerance_translation: 0.006 # arrival: |L^+ e| within these for settle_steps cycles
tolerance_rotation_deg: 0.3
settle_steps: 3
max_iterations: 300
lost_below: 3
diverge_ratio: 4.0            # diverged: the offset grew this much ...
diverge_steps: 5             # ... for this many cycles (over the first ones at the view)
max_points: 200
