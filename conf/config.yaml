# The root config. Every key is validated against framework/schema.py before anything runs;
# each plugin group (simulator, extractor, controller, estimator, strategy, perturbation)
# against the schema its plugin registered.
defaults:
  - simulator: globe
  - extractor: sift
  - strategy: fixed
  - estimator: mlp
  - controller: epipolar
  - perturbation: none
  - task: perturbed
  - _self_

seed: 0
experiment: ""
# servo: run a task; scene: teach-in, training, the view graph and its diagnostics, no run;
# cost_study: train and compare the time-to-convergence estimators; edge_study: servo along
# sampled view-graph edges and report how many arrive
job: servo
# Teach-in views, textures, datasets, models; keyed by every setting that changes them.
cache_dir: runs/cache
# Extra plugin modules to import (a plugin of your own without packaging it).
plugins: []
# Worker processes for teach-in and training runs (0: one per core).
workers: 0
# A hydra.run.dir (hydra.sweep.dir) that holds an earlier run (sweep) is refused, so that
# nothing written is lost; overwrite=true replaces the earlier one.
overwrite: false

# When a servo run ends (framework/stop.py). Arrival: the controller's estimate of the camera
# offset from the view within these tolerances (x working distance, degrees) for settle_steps
# cycles; lost: fewer matches than lost_below (never fewer than 3) for more than coast cycles
# in a row, the camera standing still meanwhile (coast=0: lost at once, the paper's reading;
# docs/design.md, Dropouts); diverged: the offset grew diverge_ratio times over diverge_steps
# cycles at one view.
stop:
  tolerance_translation: 0.006
  tolerance_rotation_deg: 0.3
  settle_steps: 3
  max_iterations: 300
  lost_below: 3
  coast: 3
  coast_motion: hold   # stand still while coasting; last: keep the last twist
  diverge_ratio: 4.0
  diverge_steps: 5

# Teach-in probes about each reference view: they estimate the moments' interaction matrix
# (central differences) and triangulate the keypoints' depths (x working distance, degrees).
teach:
  probe_translation: 0.04
  probe_rotation_deg: 3.0

# The moments (eq. 1-3): f_alpha / f_beta are O(n^2), larger matched sets are subsampled.
moments:
  max_points: 200

matcher:
  ratio: 0.8
  ransac_px: 1.0
  ransac_min: 15
  mutual: true              # mutual nearest neighbours only
  consistency_deg: 20.0     # matches must agree on the change of orientation (degrees) ...
  consistency_scale: 1.4    # ... and of scale (factor); 0 disables

# Control criteria c(I), eq. 5-9
criteria:
  n_min: 5
  n_max: 40
  bins: 10

# The view graph: an edge where two reference views share >= min_shared features (the
# paper's five), costed by the estimator's expected iterations, failures included
# (framework/estimator.py); the same for every scene. Online, a view is a candidate with
# >= strategy.min_matches matches (cost_optimal: min_shared) and an estimated success >=
# navigation.min_success.
graph:
  min_shared: 5
  # which pairs are voted on: all_pairs (every pair), flann (each view's shortlist of most
  # votes of one descriptor index over all views), auto (all_pairs up to 20000 pairs, flann beyond)
  index: auto
  neighbours: 32     # flann: nearest descriptors asked of the index per descriptor
  shortlist: 64      # flann: each view's 64 partners of most index votes (0: all with min_shared)
  strongest: 32      # RANSAC, f and c for each view's 32 partners of most votes (0: all)
  # > 0: only matches whose reference keypoint, carried by its taught depth and the views'
  # known poses, lands within this many pixels count (repeated texture); 0: the paper's count
  reprojection_px: 0
  # An overlap whose matches the taught geometry puts a median of more than this many pixels
  # off is no edge: repeated texture (the same photograph twice in a panorama), not a shared
  # part of the scene. True overlaps lie within a few pixels, repeated texture beyond 50 in
  # every scene measured (docs/design.md, Edges); 0: the paper's edges, every overlap
  alias_px: 50

# The navigation's rules beyond the paper, for every strategy (framework/recovery.py).
# The paper: navigation.recovery.enabled=false navigation.learn_costs=false
# navigation.min_success=0 stop.coast=0 graph.alias_px=0 (and for cost_optimal
# strategy.progress=false strategy.move_on=settled)
navigation:
  recovery:
    enabled: true
    budget: 10         # recoveries a run may make
    below: ${criteria.n_min}  # losing: fewer matches than a candidate needs (n_min) ...
    fraction: 0.5      # ... and fewer than this fraction of its most there
    min_matches: 12    # a view of the route to go back to shares this many with the image
    stall: 200         # stalled: cycles without a new view, the goal included (0: never)
    retrace: 30        # no view matches: retrace up to this many of the last cycles' motions
    dither: 40         # dithering: in this many cycles at one view the camera travelled a
    dither_net: 0.1    # working distance but got less than this fraction of it anywhere (0: never)
  learn_costs: true    # an arrived transition's iterations (to the costs' rule) become its edge's cost
  min_success: 0.5     # a candidate's estimated probability of converging, at least
  # views matched around the current one in a cycle, at most: those sharing the most features
  # with it (no view of the experiments' grids has more than 26 neighbours; a 10-degree
  # globe grid about 180); 0: every neighbour
  candidates: 32

# Training runs for the estimators (section III-B); cached under runs/cache/datasets/
training:
  runs: 150
  seed: 0
  candidates: 0              # targets among the nearest N views sharing >= n_min (0: all)
  starts: views              # views: near a random reference view; scene: anywhere
  spread_translation: 0.4    # x working distance
  spread_rotation_deg: 8.0
  max_iterations: 80
  convergence_ratio: 0.1
  validation_fraction: 0.15
  test_fraction: 0.25

# job=cost_study: the models compared (NAME:INPUTS, inputs f or f+c)
study:
  models: ["mlp:f", "mlp:f+c", "linear:f", "linear:f+c"]
  # Also cross-validate every model by run over this many folds (table2's r_cv: every
  # converged run held out once); 0: only the one held-out split
  folds: 5
  # The label-noise ceiling of r (report["ceiling"]): each converged training run is replayed
  # `probes` times with the camera disturbed at a random step by `translation` x the working
  # distance and `rotation_deg` (about the arrival tolerance, where SIFT noise lives); how much
  # the iterations then change is noise no estimator can explain. 0 probes: not measured
  # (it re-runs transitions: about 1 s each)
  ceiling:
    probes: 0
    translation: 0.005
    rotation_deg: 0.2
    runs: 0          # only the first this many converged runs (0: all)

# job=edge_study: `edges` directed view-graph edges drawn with `seed` among those whose views
# share >= `min_shared` features (neighbours), each servoed from the source view's pose to the
# target within `budget` iterations (edge_report.json)
edge_study:
  edges: 60
  seed: 0
  budget: 80
  min_shared: 15

# A share of the job's slow part (framework/shards.py): its training runs, or the oracle's
# view-graph edges. With count K > 0 the job does only block `index` of K into the cache and
# exits; a later job of the same settings without shards joins the K blocks.
#   python -m framework run -m +experiment=sphere_cost shard.count=4 'shard.index=range(4)'
#   python -m framework run +experiment=sphere_cost
shard:
  index: 0
  count: 0

recording:
  enabled: true
  jpeg_quality: 80
  image_every: 2     # every 2nd camera image (and the last); scalars every cycle
  background: false  # true: encode and log on the recorder's own thread (spare cores)

hydra:
  # After every multirun: summary.csv, summary.md, statistics.csv and the figures in the sweep
# directory
  # (framework/callbacks.py; rebuild with `python -m framework report SWEEP_DIR`).
  callbacks:
    sweep_report:
      _target_: framework.callbacks.SweepReport
      plots: true   # false: summary.csv, summary.md and statistics.csv only
      baseline: static   # iterations of every other strategy as a ratio to this one's
  job:
    name: run
    chdir: false
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
