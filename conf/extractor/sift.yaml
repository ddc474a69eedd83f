# OpenCV SIFT. contrast_threshold 0.015: OpenCV's default 0.04 keeps too few, noisier matches.
name: sift
n_features: 0
n_octave_layers: 3
contrast_threshold: 0.015
edge_threshold: 10.0
sigma: 1.6
mask_margin_px: 6
