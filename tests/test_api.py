"""The flat public API: every name resolves, and ``import rss_plan`` stays light."""

import subprocess
import sys

import pytest

import rss_plan

HEAVY = ("toppra", "ruckig", "casadi", "matplotlib", "plotly", "mujoco", "dask", "pymoo", "pandas")


@pytest.mark.parametrize("name", rss_plan.__all__)
def test_every_public_name_resolves(name):
    value = getattr(rss_plan, name)
    assert getattr(value, "__name__", name) == name or not callable(value)
    assert name in dir(rss_plan)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        rss_plan.nonsense  # noqa: B018


def test_import_loads_no_planning_or_plotting_library():
    code = f"import sys, rss_plan; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    loaded = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert loaded == []


def test_pipeline_through_the_flat_api():
    # the README's tour: a path, its check and its timing, from top-level names only
    platform = rss_plan.Platform.paper()
    path = rss_plan.HelixPath(30.0, 0.4, 1.5, 225.0, 1.0, 20.0)
    assert rss_plan.check_path(platform, path).feasible
    result = rss_plan.plan_trajectory(platform, path, rss_plan.MotionLimits(2.0, 20.0), rate_hz=200)
    assert result.status is rss_plan.TrajectoryStatus.TIME_OPTIMAL
    assert abs(result.omega).max() <= 2.0 * (1 + 1e-6)


def test_published_presets_through_the_flat_api():
    platform = rss_plan.PRESETS["stewartjs-hexagonal"]()
    result = rss_plan.ik(platform, platform.home[:3])
    assert result.feasible
    assert platform.drives.to_command(result.theta) == pytest.approx(
        [0.28275406324] * 6, abs=1e-10
    )  # 16.2 deg, as Stewart.js
