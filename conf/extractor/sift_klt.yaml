# SIFT every few frames, pyramidal Lucas-Kanade tracking in between (plugins/extractors/sift_klt.py).
# SIFT's settings as in sift.yaml; teach-in and the view graph detect with SIFT alone.
name: sift_klt
n_features: 0
n_octave_layers: 3
contrast_threshold: 0.015
edge_threshold: 10.0
sigma: 1.6
mask_margin_px: 6
detect_every: 6
min_kept: 0.6
window_px: 11
levels: 2
forward_backward_px: 0.5
neighbours: 8
