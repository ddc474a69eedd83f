# What a real camera does to the live images (plugins/perturbations/image.py); the reference
# views and the training runs stay clean. Each drawn anew every frame, from seed (and the run's).
name: image
occlusion: 0.0       # fraction of the image covered by `blocks` opaque rectangles
blocks: 6
noise_sigma: 0.0     # Gaussian noise, grey levels
blur_px: 0.0         # Gaussian blur, pixels
brightness: 0.0      # added, grey levels
contrast: 1.0        # factor about mid-grey
drop: 0.0            # probability that a frame is dropped (the last one is used again)
seed: 0
