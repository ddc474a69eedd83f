# OpenCV ORB: FAST corners, oriented BRIEF binary descriptors (Hamming matching).
name: orb
n_features: 1500
scale_factor: 1.2
n_levels: 8
fast_threshold: 12
mask_margin_px: 6
