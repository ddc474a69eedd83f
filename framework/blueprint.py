"""The default Rerun blueprint (viewer layout) sent with every recording of a run.

Every recording of the project has the same application id
(:data:`framework.recording.APPLICATION_ID`), so the Viewer uses one blueprint for all of
them: the recordings of a sweep, opened together (``python -m framework view SWEEP_DIR``),
show the same layout and can be compared by switching between them. The blueprint is sent as
the *default* one (``RecordingStream.save(path, default_blueprint=...)``): a layout the user
has changed in the Viewer stays active, "Reset blueprint" returns to this one.

Layout (the entity paths are those :mod:`framework.recording` logs):

* **Scene** (3D, ``/world/**``): the reference views as frusta, the goal, the view graph, the
  planned path, the current reference view, the camera with its trajectory and every scene
  entity under ``/world`` (the sphere, meshes of other scenes).
* **Current image** (2D, ``/world/camera``): the camera image with its keypoints, matches and
  the flow of each match to its reference position.
* **Reference image** (2D, ``/reference``): the image of the current reference view.
* Time series: **Feature errors** (``/errors``), **Strategy** (``/strategy``: the estimated
  cost of the cost-optimal strategy, the planned cost or goal distance of the others),
  **Matches** (``/matches``), and in tabs the task-space error, the commanded twist
  (``/twist``), the reference view's index and the per-stage timings.
* **Events** (text log, ``/events`` and ``/view/id``): start, every switch, the end; and
  config / result as text documents in tabs beside it.
"""

from __future__ import annotations

import rerun.blueprint as rrb

#: The timeline the time panel shows; the recorder logs on it.
TIMELINE = "iteration"


def default_blueprint(timeline: str = TIMELINE) -> rrb.Blueprint:
    """The layout described in the module docstring, with the time panel on ``timeline``."""
    scene = rrb.Spatial3DView(name="Scene", origin="/world", contents="$origin/**")
    images = rrb.Vertical(
        rrb.Spatial2DView(name="Current image", origin="/world/camera", contents="$origin/**"),
        rrb.Spatial2DView(name="Reference image", origin="/reference", contents="$origin/**"),
    )
    series = rrb.Vertical(
        rrb.TimeSeriesView(name="Feature errors", origin="/errors"),
        rrb.TimeSeriesView(name="Strategy (estimated cost)", origin="/strategy"),
        rrb.TimeSeriesView(name="Matches", origin="/matches"),
        rrb.Tabs(
            rrb.TimeSeriesView(name="Task error", origin="/task_error"),
            rrb.TimeSeriesView(name="Twist (camera frame)", origin="/twist"),
            rrb.TimeSeriesView(
                name="Reference view index", origin="/view", contents="/view/current"
            ),
            rrb.TimeSeriesView(name="Timing (ms)", origin="/timing_ms"),
        ),
        rrb.Tabs(
            rrb.TextLogView(name="Events", origin="/", contents=["/events", "/view/id"]),
            rrb.TextDocumentView(name="Config", origin="/config"),
            rrb.TextDocumentView(name="Result", origin="/result"),
        ),
        row_shares=[3, 2, 2, 2, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, images, series, column_shares=[4, 3, 3]),
        rrb.TimePanel(timeline=timeline),
        collapse_panels=False,
    )
