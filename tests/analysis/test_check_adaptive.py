"""The adaptive continuous check finds what the dense check finds, with far fewer samples.

Every test runs :func:`rss_plan.analysis.feasibility.check_path` twice, ``adaptive=True``
(the default: a coarse grid, the dense grid only where a margin could reach
its bound between coarse samples) and ``adaptive=False`` (the dense grid
everywhere, the reference), and compares the results: the same verdict, the
same violated stretches (condition, leg, waypoints, ends to the bisection
tolerance, worst amount) and the same smallest margins.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from rss_plan import Platform
from rss_plan.analysis._check_grid import COARSE_STEPS, DenseGrid
from rss_plan.analysis.feasibility import Condition, check_path
from rss_plan.kinematics.singularity import SingularityGuard
from rss_plan.paths import LinePath, WaypointPath
from rss_plan.planning.timing.guard_check import first_guard_violation, guard_resolution
from rss_plan.problem import load_problem, repair_problem

from _repo import PROBLEMS_DIR

PAPER = Platform.paper()
PROBLEMS = PROBLEMS_DIR
GUARD = SingularityGuard()  # the plan's default guard


def assert_same(platform, path, strict=True, **kw):
    """Both checks of ``path``; asserts they agree and returns (adaptive, dense).

    ``strict``: the smallest margins sit at the same s and leg too (not on a path with flat stretches).
    """
    dense = check_path(platform, path, adaptive=False, **kw)
    fast = check_path(platform, path, **kw)
    assert fast.feasible == dense.feasible and fast.status is dense.status
    assert [(v.condition, v.leg, v.waypoints) for v in fast.violations] == [
        (v.condition, v.leg, v.waypoints) for v in dense.violations
    ]
    tol = 2 * dense.tolerance
    for a, d in zip(fast.violations, dense.violations):
        assert abs(a.s_start - d.s_start) <= tol and abs(a.s_end - d.s_end) <= tol, (
            a.describe(),
            d.describe(),
        )
        assert (a.worst == d.worst or abs(a.worst - d.worst) <= 1e-9) and a.worst_s == d.worst_s, (
            a.describe(),
            d.describe(),
        )
    for name in ("closure", "limit", "singularity", "platform"):
        a, d = getattr(fast, name), getattr(dense, name)
        assert (a is None) == (d is None), name
        if d is None:
            continue
        if math.isnan(d.value):
            assert math.isnan(a.value), name
        else:
            assert abs(a.value - d.value) <= 1e-9, (name, a, d)
            assert (a.s, a.leg) == (d.s, d.leg) or abs(a.value - d.value) <= 1e-9 and not strict, (name, a, d)
    # where everything is refined the coarse grid costs 1/32 more, or up to 1/4 more where each waypoint piece
    # gets its own coarse samples (beyond that the check samples densely at once)
    assert fast.samples <= 1.3 * dense.samples
    return fast, dense


class Counting:
    """A task path that counts the points it is evaluated at (and hides ``poses``, so every evaluation passes
    here).

    It wraps a waypoint path, finite wherever it is defined, and says so (``finite_poses``): the adaptive
    check
    then evaluates it at its coarse and refined samples only, without a scan of the dense grid for holes.
    """

    finite_poses = True

    def __init__(self, path):
        self.path, self.points = path, 0
        self.s_start, self.s_end, self.waypoint_s = path.s_start, path.s_end, path.waypoint_s

    def evaluate(self, s):
        s = np.atleast_1d(s)
        self.points += len(s)
        return self.path.evaluate(s)


class Custom:
    """A path given by a function of s: positions (n, 3) [mm] at zero orientation, with optional waypoints."""

    def __init__(self, position, s_end=1.0, waypoint_s=None):
        self.position, self.s_start, self.s_end, self.waypoint_s = position, 0.0, s_end, waypoint_s

    def evaluate(self, s):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        pos = self.position(s)
        return SimpleNamespace(position=pos, orientation=np.zeros_like(pos))


@pytest.fixture(scope="module")
def repaired_helix(tmp_path_factory):
    """The 200-point repaired helix of problems/repair_helix_above.toml (as benchmarks/bench_jerk.py builds
    it)."""
    tmp = tmp_path_factory.mktemp("helix")
    text = (PROBLEMS / "repair_helix_above.toml").read_text().replace("samples = 120", "samples = 200")
    (tmp / "helix.toml").write_text(text)
    result = repair_problem(load_problem(tmp / "helix.toml"))
    assert result.repaired, result.message
    return WaypointPath(result.positions, result.orientation)


def test_paper_spiral_agrees_with_the_dense_check():
    problem = load_problem(PROBLEMS / "paper_spiral.toml")
    path = problem.require_path()
    fast, dense = assert_same(
        problem.platform,
        path,
        singularity_margin=GUARD.min_crank_rod_margin,
        platform_margin=GUARD.min_platform_margin,
    )
    assert fast.feasible and fast.samples < dense.samples / 10


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {
            "margin": 0.02,
            "singularity_margin": GUARD.min_crank_rod_margin,
            "platform_margin": GUARD.min_platform_margin,
        },
    ],
)
def test_repaired_helix_agrees_with_far_fewer_samples(repaired_helix, kw):
    fast, dense = assert_same(PAPER, repaired_helix, **kw)
    counted = {}
    for adaptive in (True, False):
        path = Counting(repaired_helix)
        check_path(PAPER, path, adaptive=adaptive, **kw)
        counted[adaptive] = path.points
    assert counted[False] >= dense.samples - len(dense.violations) * 64  # the dense grid, every point
    assert counted[True] * 10 < counted[False]
    assert fast.samples * 10 < dense.samples


def test_repaired_helix_with_a_margin_it_does_not_keep_agrees(repaired_helix):
    """A crank-rod margin of 2 deg: the repaired helix (kept to 0.1 deg) violates it on many stretches."""
    fast, dense = assert_same(PAPER, repaired_helix, singularity_margin=math.radians(2.0))
    assert len(dense.violations) > 0 and not dense.feasible


def _random_waypoints(rng, m):
    """m waypoints through and beyond the operating zone: x, y within 70 mm, z 215 to 300 mm, tilts up to 12
    deg."""
    pos = np.column_stack([rng.uniform(-70, 70, m), rng.uniform(-70, 70, m), rng.uniform(215, 300, m)])
    rpy = rng.uniform(-1, 1, (m, 3)) * math.radians(12)
    return WaypointPath(pos, rpy)


@pytest.mark.parametrize("seed", range(24))
def test_random_waypoint_paths_agree(seed):
    rng = np.random.default_rng(seed)
    path = _random_waypoints(rng, int(rng.integers(3, 12)))
    kw = {}
    if seed % 3 == 1:
        kw = {"margin": rng.uniform(0, 0.1), "singularity_margin": rng.uniform(0, 0.3)}
    elif seed % 3 == 2:
        kw = {"singularity_margin": GUARD.min_crank_rod_margin, "platform_margin": rng.uniform(0.01, 0.3)}
    resolution = (1e-3, 4e-3)[seed % 2]
    assert_same(PAPER, path, resolution=resolution, **kw)


@pytest.mark.parametrize("seed", range(8))
def test_small_random_steps_inside_the_zone_agree(seed):
    """Waypoints a few mm apart near the zone's top (z 270 to 290 mm): the margins stay near their bounds."""
    rng = np.random.default_rng(100 + seed)
    m = 40
    pos = np.column_stack(
        [np.cumsum(rng.normal(0, 2, m)), np.cumsum(rng.normal(0, 2, m)), 280 + np.cumsum(rng.normal(0, 1, m))]
    )
    pos[:, 2] = np.clip(pos[:, 2], 270, 290)
    path = WaypointPath(pos, np.zeros((m, 3)))
    fast, dense = assert_same(
        PAPER, path, singularity_margin=GUARD.min_crank_rod_margin, platform_margin=GUARD.min_platform_margin
    )
    assert fast.samples < dense.samples


def _axis_top() -> float:
    """The zone's upper end on the base axis at zero orientation [mm]: where a vertical line leaves it (dense
    check, to 7e-6 mm)."""
    dense = check_path(PAPER, LinePath([0, 0, 250], [0, 0, 320]), resolution=1e-4, adaptive=False)
    return 250.0 + 70.0 * min(v.s_start for v in dense.violations)


def _coarse(path, resolution):
    n = int(math.ceil((path.s_end - path.s_start) / resolution)) + 1
    inner = np.empty(0) if path.waypoint_s is None else np.asarray(path.waypoint_s, dtype=float)[1:-1]
    return DenseGrid(path.s_start, path.s_end, n, inner).coarse(COARSE_STEPS)


@pytest.mark.parametrize("delta", [1e-6, 3e-6])
def test_a_line_grazing_the_drive_limit_between_coarse_samples_is_found(delta):
    """A line along which leg 2's drive angle has a smooth minimum near s = 0.682: with a drive margin just
    ``delta`` [rad] above its smallest drive-limit margin, violated on a stretch narrower than the coarse step
    and wider than the resolution, with no coarse sample in it."""
    path = LinePath([28.7, -3.4, 245.0], [28.2, 25.3, 245.4])
    smallest = check_path(PAPER, path, adaptive=False).limit
    assert smallest.leg == 2 and 0.6 < smallest.s < 0.75
    fast, dense = assert_same(PAPER, path, margin=smallest.value + delta)
    (v,) = dense.violations
    assert v.condition is Condition.LOWER_LIMIT and 1e-3 < v.s_end - v.s_start < COARSE_STEPS * 1e-3
    coarse = _coarse(path, 1e-3)
    assert not ((coarse >= v.s_start) & (coarse <= v.s_end)).any()
    assert fast.samples * 3 < dense.samples


def test_a_short_spike_between_waypoints_is_found():
    """Waypoints 1 mm apart in x at z = 270 mm, one of them 0.3 um above the top at x = 0: the spline leaves
    the zone on a stretch shorter than the coarse step around that waypoint only."""
    top = _axis_top()
    x = np.arange(-5.0, 6.0)
    z = np.full_like(x, 270.0)
    z[5] = top + 3e-4
    path = WaypointPath(np.column_stack([x, 0 * x, z]), np.zeros((len(x), 3)))
    fast, dense = assert_same(PAPER, path)
    assert [v.condition for v in dense.violations] and all(
        v.waypoints == (4, 6) or v.waypoints == (5, 5) for v in dense.violations
    )
    assert max(v.s_end - v.s_start for v in dense.violations) < COARSE_STEPS * 1e-3


def _bump(s, c, w):
    """(1 - ((s - c) / w)^2)^4 on |s - c| < w, else 0: a C3 bump of height 1 and half-width w."""
    u = np.clip(1 - ((s - c) / w) ** 2, 0, None)
    return u**4


def test_a_narrow_bump_of_a_smooth_path_is_found():
    """Two smooth bumps in z on the axis: a wide one far out of the zone (the smallest closure margin), and
    one
    a few coarse steps wide whose top leaves the zone on a stretch narrower than a coarse step, between coarse
    samples.
    """
    top = _axis_top()
    between = 0
    for c in (0.3137, 0.5, 0.5161):

        def position(s, c=c):
            z = top - 15 + 15.02 * _bump(s, c, 0.15) + 30 * _bump(s, 1.6, 0.3)
            return np.column_stack([0 * s, 0 * s, z])

        path = Custom(position, s_end=2.0)
        fast, dense = assert_same(
            PAPER, path, strict=False
        )  # flat out of the bumps: the drive-limit margins tie
        narrow = [v for v in dense.violations if v.s_end < 1.0]
        assert narrow and max(v.s_end - v.s_start for v in narrow) < COARSE_STEPS * 1e-3
        assert dense.closure.s > 1.0 and fast.samples < 0.8 * dense.samples
        coarse = _coarse(path, 1e-3)
        between += not any(((coarse >= v.s_start) & (coarse <= v.s_end)).any() for v in narrow)
    assert (
        between >= 1
    )  # found by the bound alone: no coarse sample is violated, and it is not the smallest margin


def test_singular_circle_agrees_and_the_guard_refuses_it():
    problem = load_problem(PROBLEMS / "stewartjs_singular_circle.toml")
    path, guard = problem.require_path(), problem.guard
    resolution = guard_resolution(path.s_start, path.s_end)
    fast, dense = assert_same(
        problem.platform,
        path,
        singularity_margin=guard.min_crank_rod_margin,
        platform_margin=guard.min_platform_margin,
        resolution=resolution,
    )
    assert any(v.condition is Condition.PLATFORM for v in dense.violations)
    point = first_guard_violation(problem.platform, path, guard)
    first = min((v for v in dense.violations if v.condition is Condition.PLATFORM), key=lambda v: v.s_start)
    assert point is not None and abs(point.s - first.s_start) <= 2 * dense.tolerance


@pytest.mark.parametrize("where", ["waypoint", "grid point", "stretch"])
def test_non_finite_poses_are_violations_in_both(where):
    """NaN in the pose: only at the waypoint s = 0.5, only at the grid point s = 0.3 (a hole no margin around
    it
    shows: the adaptive check finds it by its scan of the poses), or on s in [0.3, 0.45]."""

    def position(s):
        z = 260.0 + 10 * s
        bad = {"waypoint": s == 0.5, "grid point": s == 0.3, "stretch": (s >= 0.3) & (s <= 0.45)}[where]
        return np.column_stack([0 * s, 0 * s, np.where(bad, np.nan, z)])

    path = Custom(position, waypoint_s=np.array([0.0, 0.5, 1.0]))
    fast, dense = assert_same(PAPER, path)
    assert not dense.feasible and {v.condition for v in dense.violations} == {Condition.CLOSURE}
    assert len(dense.violations) == 6
    assert fast.samples < dense.samples / 2 or where == "stretch"  # poses whose margins were computed


def test_short_paths_and_coarse_resolutions_fall_back_to_the_dense_grid():
    """Fewer than a handful of coarse intervals: the dense grid everywhere (the same samples)."""
    path = LinePath([0, 0, 250], [0, 0, 300])
    fast, dense = assert_same(PAPER, path, resolution=0.05)
    assert fast.samples == dense.samples


def _top_of_zone(platform, xy, lo=200.0, hi=320.0, iterations=50):
    """The largest feasible z at each (x, y) at zero orientation (bisection on ik's feasibility)."""
    from rss_plan import ik

    lo, hi = np.full(len(xy), lo), np.full(len(xy), hi)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        ok = ik(platform, np.column_stack([xy, mid])).feasible
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


@pytest.mark.parametrize("resolution", [0.2, 0.05, 0.01])
def test_waypoints_on_the_zone_boundary_coarse_resolution(resolution):
    """Waypoints on the zone's top: the spline between them leaves it by a hair in some pieces. At a
    resolution
    of a few steps per piece the coarse grid once held only the waypoints (32 steps are longer than a piece),
    whose margins say nothing of the bulge between them; each piece now gets coarse samples of its own."""
    m = 120
    u = np.linspace(0.0, 1.0, m)
    xy = np.column_stack([32 * np.cos(3 * np.pi * u), 32 * np.sin(3 * np.pi * u)])
    pos = np.column_stack([xy, _top_of_zone(PAPER, xy) - 1e-9])
    fast, dense = assert_same(PAPER, WaypointPath(pos), resolution=resolution, strict=False)
    assert not dense.feasible  # the case: pieces leave the zone between feasible waypoints


@pytest.mark.parametrize("intervals", [50_000, 50_001, 50_002])
def test_a_coarse_grid_one_interval_past_a_chunk(intervals):
    """The coarse margins are evaluated in chunks of COARSE_CHUNK intervals with two samples of context each
    side;
    a last chunk of one interval once had none after it (a broadcast error). A line at 1/1024 per step, 32
    steps per
    coarse interval: ``intervals`` coarse intervals exactly."""
    from rss_plan.analysis._check_grid import COARSE_CHUNK

    assert COARSE_CHUNK == 50_000
    res = 1.0 / 1024
    length = COARSE_STEPS * intervals * res
    path = LinePath([0.0, 0.0, 245.0], [5.0, 0.0, 250.0], s_start=0.0, s_end=length)
    result = check_path(PAPER, path, resolution=res)
    assert result.feasible
    assert result.samples < (intervals * COARSE_STEPS) / 10


@pytest.mark.parametrize("turns_per_step", [1.0, 0.97, 0.5])
def test_a_helix_turning_on_the_scale_of_a_coarse_step(turns_per_step):
    """A helix whose period is near the coarse step comes back to about the same phase at every coarse sample,
    where
    the margins' second differences are about 0 (found by review: whole turns went unchecked). The path's own
    derivatives show it (:func:`rss_plan.analysis._check_grid.unresolved_intervals`): those intervals are
    sampled densely.
    """
    from rss_plan.paths import HelixPath

    res, length = 1e-3, 3.2
    n = int(math.ceil(length / res)) + 1
    step = COARSE_STEPS * length / (n - 1)
    path = HelixPath(
        radius=60.0,
        omega=2 * math.pi * turns_per_step / step,
        pitch=1.0,
        z0=250.0,
        s_start=0.0,
        s_end=length,
        center=(0.0, -20.0),
    )
    fast, dense = assert_same(PAPER, path, resolution=res, strict=False)
    assert not dense.feasible and len(dense.violations) > 50


def test_a_path_of_poses_alone():
    """check_path takes a path with ``poses(s)`` and no ``evaluate`` (as the repair's one-interval view does):
    no
    derivatives, so the margins' bound alone decides; the same answer as the dense check."""

    class Poses:
        s_start, s_end, waypoint_s = 0.0, 1.0, None

        def poses(self, s):
            s = np.atleast_1d(np.asarray(s, dtype=float))
            return np.stack([20 * np.sin(3 * s), 0 * s, 250 + 45 * s], axis=1), np.zeros((len(s), 3))

    assert_same(PAPER, Poses(), resolution=1e-3)


def test_a_path_whose_derivatives_are_not_per_sample():
    """A custom path's evaluate may give derivative fields of another shape (or none): they are not read, and
    the
    check still agrees with the dense one (no error)."""

    class Odd:
        s_start, s_end, waypoint_s = 0.0, 1.0, None

        def evaluate(self, s):
            s = np.atleast_1d(np.asarray(s, dtype=float))
            pos = np.stack([20 * np.sin(3 * s), 0 * s, 250 + 45 * s], axis=1)
            return SimpleNamespace(
                position=pos, orientation=np.zeros_like(pos), d_position=np.zeros(3), omega=np.zeros(3)
            )

    assert_same(PAPER, Odd(), resolution=1e-3)
