"""Recovery and costs learned on the way (framework/recovery.py), on constructed navigations:
a scripted loop whose match counts and offsets per view the test sets, through the real
navigation run (runner.Servo), strategies and view graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from strategy_fixtures import Scene, chain_graph, matched

from framework.controller import Command
from framework.errors import ConfigError
from framework.loop import Cycle
from framework.recovery import Odometry, RecoveryRule
from framework.runner import RunInfo, Servo
from framework.schema import NavigationConfig, validate
from framework.stop import StopRule
from framework.transition import TransitionSettings
from framework.types import Features, Frame
from plugins.strategies.cost_optimal import CostOptimalConfig, CostOptimalStrategy
from plugins.strategies.static import StaticStrategy

IDS = ["s", "a", "b", "g"]
POSITIONS = [(0, 0, 0), (1, 1, 0), (1, -1, 0), (2, 0, 0)]
#: the diamond's neighbours: each sees the other with 40 matches (whatever the graph learns)
NEIGHBOURS = [{"s", "a"}, {"s", "b"}, {"a", "g"}, {"b", "g"}]
FAR = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # an offset that never settles nor grows


class ScriptedSim:
    working_distance = 1.0

    def __init__(self):
        self.pose = np.eye(4)

    def set_pose(self, pose):
        self.pose = np.asarray(pose, float)

    def get_pose(self):
        return self.pose

    def render(self):
        return Frame(np.zeros((2, 2, 3), np.uint8))

    def save_state(self):
        return None


class ScriptedLoop:
    """A loop whose cycles match ``matches(view, k)`` features with the target view at its
    k-th cycle there, with the offset ``offset(view, k)``."""

    least_matches = 3

    def __init__(self, scene: Scene, matches, offset, seen=None):
        self.sim, self.scene = ScriptedSim(), scene
        self.extractor = type(
            "E",
            (),
            {"detect": staticmethod(lambda frame: Features.empty()), "restart": lambda self: None},
        )()
        self.matches, self.offset = matches, offset
        #: matches of the other views while servoing to one: its graph neighbours share 40
        self.seen = seen or (
            lambda target, view: 40 if scene.nav.graph.g.has_edge(target, view) else 0
        )
        self.target, self.k = None, 0

    def begin(self, seed=None):
        self.target = None

    def camera(self):
        return self.sim.render()

    def observe(self, view) -> Cycle:
        self.k = self.k + 1 if view.id == self.target else 1
        self.target = view.id
        n = self.matches(view.id, self.k)
        # what the navigation sees of every view right now (strategies and recovery ask)
        for other in self.scene.counts:
            self.scene.counts[other] = n if other == view.id else self.seen(view.id, other)
        command, error = None, None
        if n >= self.least_matches:
            # the feature error: the offset itself (what the convergence rule reads)
            error = np.asarray(self.offset(view.id, self.k), float)
            command = Command(np.zeros(6), error)
        return Cycle(
            Frame(np.zeros((2, 2, 3), np.uint8)),
            Features.empty(),
            matched(n),
            error,
            command,
            {s: 0.0 for s in ("render", "extract", "match", "control")},
        )

    def act(self, cycle):
        pass


def diamond(cost_a=10.0, cost_b=20.0) -> Scene:
    graph = chain_graph(
        IDS, {("s", "a"): cost_a, ("s", "b"): cost_b, ("a", "g"): cost_a, ("b", "g"): cost_b}, "g"
    )
    scene = Scene(IDS, POSITIONS, graph, "g")
    scene.counts.update(s=60, a=0, b=0, g=0)  # the start sees s only
    scene.estimator.costs.update(s=1.0, a=cost_a, b=cost_b, g=cost_a)
    return scene


def navigate(
    scene,
    strategy,
    matches=None,
    offset=None,
    navigation=None,
    max_iterations=200,
    seen=None,
    coast=0,
    loop=None,
):
    """The navigation through the scripted loop (which does not coast: ``coast`` only makes
    the losing test tolerate that many losing cycles in a row, as the stop rule's ``coast``),
    or through ``loop``."""
    loop = loop or ScriptedLoop(scene, matches, offset, seen)
    rule = StopRule(max_iterations=max_iterations, coast=coast)
    servo = Servo(loop, strategy, rule, navigation=navigation)
    info = RunInfo(Path("."), {}, loop.sim, scene.nav.views, np.eye(4), "g")
    scene.nav.start_features = servo.start(info.start_pose)
    return servo.run(info, scene.nav)


def at_once(view, k):
    return np.zeros(6)  # settles after the stop rule's settle steps


def a_fades(view, k):
    """View a loses its features after a few cycles (32, 25, 18, 11, 4: losing at 4, fewer
    than a candidate needs); every other view keeps 40."""
    if view == "a":
        return max(32 - 7 * k, 0)
    return 40


def test_a_transition_losing_its_features_goes_back_and_replans():
    scene = diamond()
    result = navigate(
        scene, StaticStrategy(), a_fades, lambda v, k: FAR if v == "a" else np.zeros(6)
    )
    assert result["status"] == "converged", result["reason"]
    # planned s -> a -> g; a fades, back to s (the route's last view that still matches),
    # the edge s -> a is gone, and the new plan goes round through b
    assert result["view_sequence"] == ["s", "a", "s", "b", "g"]
    (event,) = result["recoveries"]
    assert (event["failed"], event["origin"], event["to"], event["cause"]) == (
        "a",
        "s",
        "s",
        "losing",
    )
    assert event["matches"] < 5 and event["to_matches"] >= 12
    assert not scene.nav.graph.g.has_edge("s", "a")
    assert ("s", "a") in scene.nav.failed


def test_a_dropout_of_a_few_cycles_is_no_failing_transition():
    """Two cycles of 4 matches (an occlusion) while servoing to a: within the stop rule's
    coast of 3 the transition goes on; without it, it is losing and the run goes back."""

    def a_blinks(view, k):
        return 4 if (view == "a" and k in (3, 4)) else 40

    def a_settles_late(view, k):
        return FAR if (view == "a" and k < 10) else np.zeros(6)

    tolerant = navigate(diamond(), StaticStrategy(), a_blinks, a_settles_late, coast=3)
    assert tolerant["status"] == "converged", tolerant["reason"]
    assert tolerant["recoveries"] == [] and tolerant["view_sequence"] == ["s", "a", "g"]
    strict = navigate(diamond(), StaticStrategy(), a_blinks, a_settles_late, coast=0)
    assert [e["cause"] for e in strict["recoveries"]] == ["losing"]
    assert strict["view_sequence"] == ["s", "a", "s", "b", "g"]

    # a losing view that stays so is failing after the coast all the same
    def a_stays_low(view, k):
        return 4 if (view == "a" and k >= 3) else 40

    late = navigate(diamond(), StaticStrategy(), a_stays_low, a_settles_late, coast=3)
    (event,) = late["recoveries"]
    assert (
        event["cause"] == "losing"
        and event["iteration"] - strict["recoveries"][0]["iteration"] == 3
    )


def test_an_exhausted_recovery_budget_ends_lost():
    scene = diamond()

    def both_fade(view, k):
        return max(30 - 6 * k, 0) if view in ("a", "b") else 40

    navigation = NavigationConfig(recovery=RecoveryRule(budget=1))
    offset = lambda v, k: FAR if v in ("a", "b") else np.zeros(6)  # noqa: E731
    result = navigate(scene, StaticStrategy(), both_fade, offset, navigation)
    assert result["status"] == "lost"
    assert len(result["recoveries"]) == 1
    assert "navigation.recovery.budget" in result["reason"]


def test_without_recovery_the_run_ends_at_the_first_failure_as_in_the_paper():
    scene = diamond()
    navigation = NavigationConfig(recovery=RecoveryRule(enabled=False), learn_costs=False)
    result = navigate(
        scene, StaticStrategy(), a_fades, lambda v, k: FAR if v == "a" else np.zeros(6), navigation
    )
    assert result["status"] == "lost"
    assert result["recoveries"] == []
    assert result["view_sequence"] == ["s", "a"]
    assert result["reason"].startswith("0 matches with view a (fewer than 3)")


def test_a_diverging_transition_is_recovered_too():
    scene = diamond()

    def grows(view, k):
        return np.array([0.05 * 1.5**k, 0, 0, 0, 0, 0]) if view == "a" else np.zeros(6)

    result = navigate(scene, StaticStrategy(), lambda v, k: 40, grows)
    assert result["status"] == "converged", result["reason"]
    assert [e["cause"] for e in result["recoveries"]] == ["diverged"]
    assert result["view_sequence"] == ["s", "a", "s", "b", "g"]


def test_lost_only_when_no_view_matches_any_more():
    scene = diamond()

    def all_gone(view, k):
        return 40 if (view == "s" and k < 5) else 0

    def no_view(view, k):
        return FAR

    # s is servoed to and then every view loses every feature: nothing to go back to
    result = navigate(scene, StaticStrategy(), all_gone, no_view, seen=lambda t, v: 0)
    assert result["status"] == "lost"
    assert result["recoveries"] == []
    assert result["reason"].startswith("no reference view shares 5 features")


class DrivingSim(ScriptedSim):
    """A camera on a line: a twist moves it ``twist[0]`` along x in one control period."""

    def apply_twist(self, twist):
        self.pose = self.pose.copy()
        self.pose[0, 3] += float(twist[0])


class DrivingLoop(ScriptedLoop):
    """Servoing to ``a`` drives the camera one step along x a cycle (to every other view it
    stands still); view a is seen up to x = 3, the others up to x = 2, no view beyond (and at
    the start, s only)."""

    def __init__(self, scene):
        super().__init__(scene, self.visible, lambda v, k: FAR if v == "a" else np.zeros(6))
        self.seen = lambda target, view: self.visible(view)
        self.sim = DrivingSim()
        self.started = False

    def visible(self, view, k=0):
        return 40 if self.sim.pose[0, 3] <= (3 if view == "a" else 2) else 0

    def camera(self):  # what the navigation sees of every view from here
        for view in self.scene.counts if self.started else ():
            self.scene.counts[view] = self.visible(view)
        return self.sim.render()

    def observe(self, view):
        self.started = True
        cycle = super().observe(view)
        if cycle.command is not None and view.id == "a":
            cycle.command = Command(np.array([1.0, 0, 0, 0, 0, 0]), cycle.command.offset)
        return cycle

    def act(self, cycle):
        if cycle.command is not None:
            self.sim.apply_twist(cycle.command.twist)


@pytest.mark.parametrize("retrace", [30, 0])
def test_with_no_view_left_the_camera_retraces_its_motion_until_one_matches(retrace):
    """Servoing to a (s -> a -> g planned) drives the camera to x = 4, where no view matches:
    it retraces two cycles of its own motion to x = 2, where s matches again, goes back to s
    and re-plans round through b; without retracing the run is lost there."""
    scene = diamond()
    loop = DrivingLoop(scene)
    navigation = NavigationConfig(recovery=RecoveryRule(retrace=retrace))
    result = navigate(scene, StaticStrategy(), navigation=navigation, loop=loop)
    if not retrace:
        assert result["status"] == "lost" and result["recoveries"] == []
        assert result["reason"].startswith("no reference view shares 5 features")
        return
    assert result["status"] == "converged", result["reason"]
    assert result["view_sequence"] == ["s", "a", "s", "b", "g"]
    (event,) = result["recoveries"]
    assert [event[k] for k in ("failed", "cause", "to", "retraced")] == ["a", "lost", "s", 2]
    assert loop.sim.pose[0, 3] == 2.0  # where s was seen again, no further
    assert ("s", "a") in scene.nav.failed


def test_costs_learned_on_the_way_replace_the_estimate_and_replan():
    scene = diamond(cost_a=10.0, cost_b=20.0)

    def slow_at_a(view, k):
        return FAR if (view == "a" and k < 30) else np.zeros(6)

    result = navigate(scene, StaticStrategy(), lambda v, k: 40, slow_at_a)
    assert result["status"] == "converged", result["reason"]
    learned = {(x["from"], x["to"]): x["iterations"] for x in result["learned_costs"]}
    # a took 32 cycles to settle (29 far, then the stop rule's 3 settle steps)
    assert learned[("s", "a")] == 32
    graph = scene.nav.graph
    assert graph.edge_cost("s", "a") == 32
    # the graph re-planned with what was seen: from s, the route through b is cheaper now
    assert graph.path("s") == ["s", "b", "g"]
    assert graph.cost_to_go["s"] == pytest.approx(40.0)


def test_cost_optimal_moves_on_once_the_transition_has_converged_by_the_cost_rule():
    """The estimator's costs count to the convergence rule of the training runs (section
    III-B), not to the camera settling: at a view short of the goal, cost_optimal leaves in
    the cycle its error meets that rule, long before the stop rule's tolerance would hold;
    the cycles it took are what the graph learns (in the costs' own unit)."""
    result = _closing_in_at_a(TransitionSettings(thresholds=(0.1,) * 6))
    assert result["view_sequence"] == ["s", "a", "g"]
    # a (switched to at cycle 10, confirmed twice) met the rule at its 20th cycle there
    # (0.5 - 0.02 x 20 = 0.1), its error still 0.1 working distances, far outside the stop
    # rule's tolerance
    learned = {(x["from"], x["to"]): x["iterations"] for x in result["learned_costs"]}
    assert learned[("s", "a")] == 20
    # left in that cycle (30): g's 3 settle steps later the run is over
    assert result["status"] == "converged" and result["iterations"] == 33


def _closing_in_at_a(rule, move_on="reached"):
    """s -> a -> g, the error at a falling by 0.02 a cycle from 0.5 (0 from a's 25th cycle),
    none at g; from a, g looks dear (staying scores better), so only a's arrival moves the run
    on."""
    scene = diamond(cost_a=10.0, cost_b=20.0)
    scene.estimator.costs.update(a=0.5, g=30.0)
    scene.nav.transition = rule

    def closing_in(view, k):
        if view == "g":
            return np.zeros(6)
        return np.array([max(0.5 - 0.02 * k, 0.0), 0, 0, 0, 0, 0]) if view == "a" else FAR

    cfg = CostOptimalConfig(every=5, confirmations=2, neighbourhood=0, move_on=move_on)
    return navigate(scene, CostOptimalStrategy(cfg), lambda v, k: 40, closing_in, max_iterations=60)


@pytest.mark.parametrize(
    ("rule", "move_on"), [(None, "reached"), (TransitionSettings(thresholds=(0.1,) * 6), "settled")]
)
def test_cost_optimal_moves_on_when_settled_without_the_rule_or_when_told(rule, move_on):
    """Without the estimator's rule, or with ``strategy.move_on=settled``, the strategy leaves a
    on settling only: the error is 0 from a's 25th cycle, the stop rule's 3 settle steps
    follow."""
    result = _closing_in_at_a(rule, move_on)
    assert result["view_sequence"] == ["s", "a", "g"]
    assert result["status"] == "converged" and result["iterations"] == 40
    learned = {(x["from"], x["to"]): x["iterations"] for x in result["learned_costs"]}
    # what the graph learns is the rule's cycles when there is one (its costs' unit)
    assert learned[("s", "a")] == (27 if rule is None else 20)


def test_costs_are_not_learned_when_switched_off():
    scene = diamond()
    navigation = NavigationConfig(learn_costs=False)
    result = navigate(scene, StaticStrategy(), lambda v, k: 40, at_once, navigation)
    assert result["status"] == "converged"
    assert result["learned_costs"] == []
    assert scene.nav.graph.edge_cost("s", "a") == 10.0


def test_cost_optimal_is_not_offered_the_failed_transition_again():
    scene = diamond(cost_a=5.0, cost_b=50.0)
    strategy = CostOptimalStrategy(CostOptimalConfig(every=5, confirmations=1, neighbourhood=0))

    def a_fades_late(view, k):
        if view == "a":
            return max(40 - 4 * k, 0)
        return 40

    def seen(target, view):  # from a, only s is in sight: the camera cannot move on to g
        if target == "a":
            return 40 if view == "s" else 0
        return 40 if {target, view} in NEIGHBOURS else 0

    offset = lambda v, k: FAR if v == "a" else np.zeros(6)  # noqa: E731
    result = navigate(scene, strategy, a_fades_late, offset, seen=seen)
    assert result["status"] == "converged", result["reason"]
    assert result["recoveries"][0]["failed"] == "a"
    after = result["view_sequence"][result["view_sequence"].index("a") + 1 :]
    assert "a" not in after  # never chosen from s again


@pytest.mark.parametrize(
    "override, message",
    [
        ("navigation.recovery.budget=-1", "navigation.recovery.budget: -1; allowed: 0 or more"),
        ("navigation.recovery.fraction=2", "navigation.recovery.fraction: 2; allowed: between"),
        ("navigation.recovery.min_matches=1", "navigation.recovery.min_matches: 1; allowed: 3"),
        ("navigation.recovery.retrace=-2", "navigation.recovery.retrace: -2; allowed: 0 or more"),
        ("navigation.recovery.dither=-1", "navigation.recovery.dither: -1; allowed: 0 or more"),
        (
            "navigation.recovery.dither_net=1.5",
            "navigation.recovery.dither_net: 1.5; allowed: betw",
        ),
        ("navigation.min_success=nan", "navigation.min_success: nan; allowed: between 0 and 1"),
    ],
)
def test_bad_navigation_settings_are_one_line(override, message):
    key, value = override.split("=")
    section, *rest = key.split(".")
    raw: dict = {}
    node = raw
    for part in [section, *rest[:-1]]:
        node = node.setdefault(part, {})
    node[rest[-1]] = float(value) if "." in value or value == "nan" else int(value)
    with pytest.raises(ConfigError) as err:
        validate(raw)
    assert message in str(err.value)


def test_a_stalled_transition_is_recovered():
    """a keeps its features but the camera never arrives there: after ``stall`` cycles the
    run goes back and takes the other route."""
    scene = diamond()
    navigation = NavigationConfig(recovery=RecoveryRule(stall=20))
    offset = lambda v, k: FAR if v == "a" else np.zeros(6)  # noqa: E731
    result = navigate(scene, StaticStrategy(), lambda v, k: 40, offset, navigation)
    assert result["status"] == "converged", result["reason"]
    (event,) = result["recoveries"]
    assert (event["failed"], event["cause"], event["to"]) == ("a", "stalled", "s")
    assert result["view_sequence"] == ["s", "a", "s", "b", "g"]


def test_a_dead_end_is_left_after_the_stall_budget():
    """distance arrives at a, from which the goal is out of sight: it would wait there for
    ever. After ``stall`` cycles the run goes back, and the route through b arrives."""
    from plugins.strategies.distance import DistanceConfig, DistanceStrategy

    scene = diamond()

    def seen(target, view):  # from a the goal is out of sight
        if target == "a":
            return 40 if view == "s" else 0
        return 40 if {target, view} in NEIGHBOURS else 0

    navigation = NavigationConfig(recovery=RecoveryRule(stall=30))
    strategy = DistanceStrategy(DistanceConfig(min_matches=5, neighbourhood=0))
    result = navigate(scene, strategy, lambda v, k: 40, at_once, navigation, seen=seen)
    assert result["status"] == "converged", result["reason"]
    assert [(e["failed"], e["cause"]) for e in result["recoveries"]] == [("a", "stalled")]
    assert result["view_sequence"][-2:] == ["b", "g"]


def test_going_back_and_forth_between_two_views_is_a_stall():
    """A strategy flipping between s and a (a limit cycle no hysteresis stopped) makes no
    progress: after ``stall`` cycles without a new view the run recovers, and the flip is
    marked failed."""
    from framework.strategy import Strategy

    class FlipFlop(Strategy):
        def start(self, nav):
            self.nav, self.calm = nav, False
            return "s"

        def select(self, obs):
            if self.calm:  # after a recovery: the plan
                path = self.nav.graph.path(obs.current_view)
                return path[1] if obs.settled and len(path) > 1 else obs.current_view
            if obs.iteration % 5:
                return obs.current_view
            return "a" if obs.current_view == "s" else "s"

        def recovered(self, view):
            self.calm = True

    scene = diamond()
    navigation = NavigationConfig(recovery=RecoveryRule(stall=40))
    result = navigate(scene, FlipFlop(), lambda v, k: 40, lambda v, k: FAR, navigation)
    event = result["recoveries"][0]
    # the last new view (a) came at iteration 5: forty cycles later the run has stalled
    assert event["cause"] == "stalled" and event["iteration"] == 45
    # it flipped every five cycles until then
    assert result["view_sequence"][:9] == ["s", "a", "s", "a", "s", "a", "s", "a", "s"]


def test_losing_means_fewer_matches_than_a_candidate_needs():
    """One floor for both: a view is a candidate with criteria.n_min matches, and the view
    being servoed to is being lost below it (the config ties the two)."""
    from conftest import compose_config

    from framework.schema import validate

    assert validate(compose_config([])).navigation.recovery.below == 5
    cfg = validate(compose_config(["criteria.n_min=7"]))
    assert cfg.navigation.recovery.below == cfg.criteria.n_min == 7


def test_the_starts_failed_transition_is_not_offered_again_from_the_view_gone_back_to():
    """The start's own transition has no origin view: when it fails, the view the run goes
    back to is where the camera returns to, and the failed view is no way on from there
    either. Static's first view a fades; back at s the plan goes round through b instead of
    trying a again (and recovering a second time)."""
    scene = diamond(cost_a=5.0, cost_b=20.0)
    scene.counts.update(s=60, a=40)  # the start sees s and a: a, cheaper, begins the path
    result = navigate(
        scene, StaticStrategy(), a_fades, lambda v, k: FAR if v == "a" else np.zeros(6)
    )
    assert result["status"] == "converged", result["reason"]
    (event,) = result["recoveries"]
    assert (event["failed"], event["origin"], event["to"]) == ("a", "", "s")
    assert result["view_sequence"] == ["a", "s", "b", "g"]
    assert {("", "a"), ("s", "a")} <= scene.nav.failed


class WanderingLoop(ScriptedLoop):
    """Every view keeps its features (40 matches) and its offset (``FAR`` at a, settled at
    once elsewhere); servoing to a, the camera is driven by ``drive(k)``, the twist of its
    k-th cycle there (the camera's true motion, which the run sees only as the twists it
    applied)."""

    def __init__(self, scene, drive):
        super().__init__(
            scene, lambda v, k: 40, lambda v, k: FAR if v == "a" else np.zeros(6), lambda t, v: 40
        )
        self.drive = drive

    def observe(self, view):
        cycle = super().observe(view)
        if view.id == "a":
            cycle.command = Command(np.asarray(self.drive(self.k), float), cycle.command.offset)
        return cycle


#: the scripted run has left s for a by this cycle (s settles at once, within the stop rule's
#: settle steps)
SETTLE_AT_S = 5


def to_and_fro(k):
    """A law whose direction flips every cycle: 0.05 working distances one way, then back."""
    return np.array([0.05 if k % 2 else -0.05, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_a_dithering_transition_is_recovered_long_before_the_stall():
    """Servoing to a (s -> a -> g planned), the camera goes to and fro at full speed: after
    ``dither`` (40) cycles it has travelled two working distances and got nowhere; the run
    goes back to s and takes the route through b, long before the stall rule's 200 cycles."""
    scene = diamond()
    result = navigate(scene, StaticStrategy(), loop=WanderingLoop(scene, to_and_fro))
    assert result["status"] == "converged", result["reason"]
    (event,) = result["recoveries"]
    assert (event["failed"], event["cause"], event["to"]) == ("a", "dithering", "s")
    assert 40 < event["iteration"] <= SETTLE_AT_S + 40
    assert result["view_sequence"] == ["s", "a", "s", "b", "g"]


def test_without_the_dithering_rule_the_stall_rule_ends_it():
    scene = diamond()
    navigation = NavigationConfig(recovery=RecoveryRule(dither=0))
    loop = WanderingLoop(scene, to_and_fro)
    result = navigate(scene, StaticStrategy(), navigation=navigation, loop=loop, max_iterations=400)
    (event,) = result["recoveries"]
    assert event["cause"] == "stalled" and event["iteration"] >= 200


@pytest.mark.parametrize(
    "drive",
    [
        lambda k: np.array([0.02, 0, 0, 0, 0, 0]),  # slow but steady: 0.8 wd in 40 cycles
        lambda k: np.array([0.05, 0, 0, 0, 0, 0.02]),  # full speed on a wide curve
        lambda k: np.array([0.05 * 0.97**k, 0, 0, 0, 0, 0]),  # closing in, slowing down
    ],
    ids=["slow", "curving", "converging"],
)
def test_a_transition_that_gets_somewhere_is_never_dithering(drive):
    """However slow, curved or decelerating, a camera that gets somewhere is left to its
    transition (here to the iteration budget: a never arrives)."""
    scene = diamond()
    result = navigate(scene, StaticStrategy(), loop=WanderingLoop(scene, drive), max_iterations=150)
    assert result["recoveries"] == [] and result["status"] == "timeout"


def test_the_odometry_follows_the_applied_twists_in_the_cameras_own_frame():
    """A quarter turn about the optical axis, then one working distance along the camera's
    x: the camera has gone along the start frame's y, 1 wd from where it was (2 wd of travel
    for a working distance of 0.5)."""
    odometry = Odometry(working_distance=0.5, keep=4)
    odometry.add(np.array([0, 0, 0, 0, 0, np.pi / 2]))
    odometry.add(np.array([0.5, 0, 0, 0, 0, 0]))
    odometry.add(np.array([0.5, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(odometry.positions[-1], [0, 2, 0], atol=1e-12)
    assert odometry.travelled[-1] == pytest.approx(2.0)
    assert not odometry.dithering(2, 0.1)
    odometry.add(np.array([-0.5, 0, 0, 0, 0, 0]))
    odometry.add(np.array([-0.5, 0, 0, 0, 0, 0]))
    assert odometry.dithering(4, 0.1)  # 4 wd travelled, back where it was
    assert len(odometry.positions) == 5  # no more than the window is kept
