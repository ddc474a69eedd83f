# Two phases (plugins/controllers/epipolar.py): far from the view the rotation from the
# essential matrix of the matched keypoints and the translation from the derotated moments;
# near it (latched hand-over) point-feature IBVS on all matched keypoints with their depths
# triangulated at teach-in. Lengths are fractions of the working distance.
name: epipolar
gain: 0.3
max_translation: 0.05        # twist saturation per control period (one common factor)
max_rotation_deg: 4.0
ransac_px: 1.0               # RANSAC threshold of the essential matrix, pixels
min_inliers: 12              # E's rotation is trusted with this many inliers ...
roll_agreement_deg: 20.0     # ... while its roll agrees with the keypoints' f_gamma
handover_rotation_deg: 1.5   # hand over to point IBVS when E's rotation is below this ...
handover_parallax: 0.02      # ... and the derotated parallax (about t / Z) below this
pnp_min_inliers: 6           # too few for E: the rotation from PnP on the taught depths (0: never)
pnp_px: 2.0                  # with this many inliers within this many pixels
normalise_rows: true
