# The paper's robot experiment (section IV-B): the inner surface of a semi-cylinder (arc
# 1.8 m, height 0.4 m) seen by a camera on a 5-DOF Katana-like arm, in PyBullet (TinyRenderer).
name: cylinder
texture: ""          # empty: the panorama built from scikit-image's photographs; or any image
panorama_seed: 0
texture_width: 2700  # pixels across the built panorama (its height follows the wall's aspect)
arc_length: 1.8      # metres, the half circle's arc (radius 1.8 / pi)
wall_height: 0.4
distance: 0.2        # camera-to-wall distance at the reference views, metres
width: 320
height: 240
hfov_deg: 60.0
columns: 15          # reference-view grid: ids r<row>_c<col>, r0_c00 upper left
rows: 6
col_step_deg: 10.0
row_step: 0.05       # metres
damping: 0.01        # damped least squares (differential kinematics)
substeps: 4          # integration steps of the joint velocities per control period
keep_level: true     # hold the optical axis level (the moments cannot observe pitch here)
