# OpenCV ORB: FAST corners, oriented BRIEF binary descriptors (Hamming matching).
# Use it with matcher.mutual=false: binary descriptors have many near ties, and the mutual
# nearest-neighbour check drops too many true matches (seed 3 of sphere_local: 118 iterations
# without it, a timeout with it).
name: orb
n_features: 1500
scale_factor: 1.2
n_levels: 8
fast_threshold: 12
mask_margin_px: 6
