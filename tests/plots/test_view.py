"""The 3D viewer: the drawn rig is the computed one, frames are the decimated samples, the HTML works in a
real
headless Chromium without a network, the GIF, and ``rss-plan view`` with its input errors."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rss_plan import Platform, closure_residual, crank_tips, ik, platform_joints_world
from rss_plan.cli import main
from rss_plan.errors import ProblemFileError
from rss_plan.io import TRAJECTORY_COLUMNS, TrajectoryTable, write_trajectory_csv
from rss_plan.rigs.scene import MAX_FRAMES, check_trajectory, decimate, leg_closeness

plotly = pytest.importorskip("plotly", reason="the view extra (plotly) is not installed")

from rss_plan.plots.view import (  # noqa: E402
    DYNAMIC_TRACE_NAMES,
    LEG_TRACE_NAMES,
    figure,
    write_html,
    zone_surfaces,
)  # noqa: E402

from _repo import PROBLEMS_DIR  # noqa: E402

PROBLEMS = PROBLEMS_DIR
PAPER = Platform.paper()
# a small rig of the same design (a hobby size: 60 mm base circle, 20 mm cranks, 75 mm rods)
SMALL = Platform.from_parameters(60.0, 45.0, math.pi / 9, math.pi / 12, 12.0, 5.0, 20.0, 75.0, name="small")
CHROMIUM = Path("/usr/bin/chromium")


def _trajectory(
    platform: Platform, duration: float = 2.0, rate: float = 1000.0, seed: int = 0
) -> TrajectoryTable:
    """A wavy helix about the platform's home pose with a turning orientation, drive angles by IK."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration * rate) + 1) / rate
    scale = float(platform.crank_lengths[0])
    phase = rng.uniform(0, 2 * np.pi, 3)
    w = 2 * np.pi / duration
    position = (
        platform.home_position
        - [0.0, 0.0, 0.5 * scale]
        + 0.15
        * scale
        * np.column_stack(
            [np.sin(w * t + phase[0]), np.cos(w * t + phase[1]), 0.5 * np.sin(2 * w * t + phase[2])]
        )
    )
    orientation = np.radians(4.0) * np.column_stack([np.sin(w * t), np.sin(2 * w * t), np.cos(w * t)])
    solved = ik(platform, position, orientation)
    assert solved.feasible.all()
    omega = np.gradient(
        solved.theta, t, axis=0
    )  # rates that match theta(t): trajectory files are checked for it
    return TrajectoryTable(t, position, orientation, solved.theta, omega, np.gradient(omega, t, axis=0))


def _trace(container, name):
    return next(t for t in container if t.name == name)


def _points(trace) -> np.ndarray:
    return np.column_stack(
        [np.asarray(trace.x, dtype=float), np.asarray(trace.y, dtype=float), np.asarray(trace.z, dtype=float)]
    )


# ---------------------------------------------------------------------------
# the figure: geometry read back, frames
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("platform", [PAPER, SMALL], ids=["paper", "small"])
def test_drawn_rig_is_the_computed_rig(platform):
    traj = _trajectory(platform)
    fig = figure(platform, traj)
    dynamic = [i for i, t in enumerate(fig.data) if t.name in DYNAMIC_TRACE_NAMES]
    assert [fig.data[i].name for i in dynamic] == list(DYNAMIC_TRACE_NAMES)
    rng = np.random.default_rng(1)
    picks = sorted({0, len(fig.frames) - 1, *rng.choice(len(fig.frames), 6, replace=False).tolist()})
    up = np.array([0.0, 0.0, 1.0])
    for f in picks:
        frame = fig.frames[f]
        assert list(frame.traces) == dynamic
        k = int(frame.name)  # the sample index
        theta, pos, rpy = traj.theta[k], traj.position[k], traj.orientation[k]
        # CONVENTIONS, independently of crank_tips: C_i = A_i + l1 (sin theta u_i + cos theta e_z)
        tips = platform.base_joints + platform.crank_lengths[:, None] * (
            np.sin(theta)[:, None] * platform.crank_directions + np.cos(theta)[:, None] * up
        )
        np.testing.assert_allclose(tips, crank_tips(platform, theta), atol=1e-12)
        joints = platform_joints_world(platform, pos, rpy)
        for i, name in enumerate(LEG_TRACE_NAMES):
            leg = _points(_trace(frame.data, name))
            np.testing.assert_allclose(leg[0], platform.base_joints[i], atol=1e-12)
            np.testing.assert_allclose(leg[1], tips[i], atol=1e-9)
            np.testing.assert_allclose(leg[2], joints[i], atol=1e-9)
            assert abs(np.linalg.norm(leg[2] - leg[1]) - platform.rod_lengths[i]) < 1e-9
            assert abs(np.linalg.norm(leg[1] - leg[0]) - platform.crank_lengths[i]) < 1e-9
        ring = _points(_trace(frame.data, "platform"))
        np.testing.assert_allclose(ring[:6], joints, atol=1e-9)
        np.testing.assert_allclose(ring[6], joints[0], atol=1e-9)
        np.testing.assert_allclose(_points(_trace(frame.data, "platform centre O"))[0], pos, atol=1e-12)
        assert f"t = {traj.t[k]:.3f} s" in frame.layout.title.text
        assert f"{np.degrees(theta[0]):.1f}" in frame.layout.title.text
    # the figure's own traces are frame 0
    np.testing.assert_allclose(
        _points(_trace(fig.data, "leg 1")), _points(_trace(fig.frames[0].data, "leg 1"))
    )


def test_frames_are_the_decimated_samples_and_play_in_real_time():
    traj = _trajectory(PAPER, duration=2.0)
    chosen = decimate(traj.t)
    fig = figure(PAPER, traj)
    assert (
        len(fig.frames) == len(chosen.index) == 60
    )  # 2 s at 1 kHz, 30 frames per second: 34 ms steps, plus the last
    assert [int(f.name) for f in fig.frames] == chosen.index.tolist()
    steps = np.diff(traj.t[chosen.index])
    np.testing.assert_allclose(steps[:-1], chosen.frame_seconds, rtol=1e-9)
    play = fig.layout.updatemenus[0].buttons[0]
    assert play.label == "Play (real time)"
    assert play.args[1]["frame"]["duration"] == pytest.approx(1000.0 * chosen.frame_seconds)
    assert play.args[1]["frame"]["duration"] == pytest.approx(1000.0 * np.median(steps))
    assert len(fig.layout.sliders[0].steps) == len(fig.frames)


def test_decimation_caps_and_the_size_of_a_ten_second_file(tmp_path):
    t = np.arange(10001) / 1000.0
    for cap in (2, 7, 50, MAX_FRAMES):
        chosen = decimate(t, max_frames=cap)
        assert 2 <= len(chosen.index) <= cap and chosen.index[0] == 0 and chosen.index[-1] == 10000
        assert np.all(np.diff(chosen.index) > 0)
    traj = _trajectory(PAPER, duration=10.0)
    fig = figure(PAPER, traj, zone=zone_surfaces(PAPER, points=40))
    assert len(fig.frames) == len(decimate(traj.t).index) <= MAX_FRAMES
    out = write_html(fig, tmp_path / "ten.html")
    assert out.stat().st_size < 10_000_000
    with pytest.raises(ValueError, match="strictly increasing"):
        decimate([0.0, 0.2, 0.1])


def test_pose_figure_and_its_errors():
    fig = figure(PAPER, pose=[10.0, -5.0, 240.0, 0.02, -0.01, 0.05])
    assert len(fig.frames) == 0
    theta = ik(PAPER, [10.0, -5.0, 240.0], [0.02, -0.01, 0.05]).theta
    np.testing.assert_allclose(_points(_trace(fig.data, "leg 3"))[1], crank_tips(PAPER, theta)[2], atol=1e-9)
    home = figure(SMALL)
    np.testing.assert_allclose(_points(_trace(home.data, "platform centre O"))[0], SMALL.home_position)
    with pytest.raises(ValueError, match="outside the operating zone.*leg 1"):
        figure(PAPER, pose=[0, 0, 400])
    with pytest.raises(ValueError, match="not both"):
        figure(PAPER, _trajectory(PAPER), pose=[0, 0, 250])
    with pytest.raises(ValueError, match=r"shape \(3,\) or \(6,\)"):
        figure(PAPER, pose=[0, 250])


def test_zone_surfaces_are_the_zone_bounds():
    rpy = np.radians([3.0, -2.0, 10.0])
    zone = zone_surfaces(PAPER, rpy, points=30)
    rng = np.random.default_rng(2)
    columns = np.argwhere(np.isfinite(zone.z_max))
    for i, j in columns[rng.choice(len(columns), 25, replace=False)]:
        x, y = zone.x[i], zone.y[j]
        for bound, outward in ((zone.z_max[i, j], 1.0), (zone.z_min[i, j], -1.0)):
            assert ik(PAPER, [x, y, bound - outward * 1e-4], rpy).feasible
            if 60.0 + 1e-3 < bound < 296.0 - 1e-3:  # not the box's floor or roof
                assert not ik(PAPER, [x, y, bound + outward * 1e-4], rpy).feasible
    fig = figure(PAPER, zone=zone)
    surfaces = [t for t in fig.data if t.type == "surface"]
    assert len(surfaces) == 2 and {t.legendgroup for t in surfaces} == {"zone"}
    assert [t.showlegend for t in surfaces] == [True, False]  # one legend entry shows and hides both
    np.testing.assert_array_equal(np.asarray(surfaces[0].z), zone.z_max.T)


def test_leg_closeness_is_zero_far_from_limits_and_one_at_them():
    home = ik(PAPER, [0, 0, 250]).theta
    assert leg_closeness(PAPER, home, [0, 0, 250]).max() == 0.0
    top = zone_surfaces(PAPER, points=21)
    i, j = len(top.x) // 2, len(top.y) // 2
    edge = [top.x[i], top.y[j], top.z_max[i, j] - 1e-7]
    assert leg_closeness(PAPER, ik(PAPER, edge).theta, edge).max() > 0.999
    theta = home.copy()
    theta[2] = PAPER.drive_limits[2, 1]  # leg 3 at its upper drive limit
    c = leg_closeness(PAPER, theta, [0, 0, 250])
    assert c[0, 2] == 1.0 and c[0, [0, 1, 3, 4, 5]].max() == 0.0


def test_trajectory_of_another_platform_and_bad_values_are_refused():
    traj = _trajectory(PAPER)
    other = Platform.from_parameters(170.0, 160.0, math.pi / 6, math.pi / 18, 45.0, 15.0, 68.0, 170.0)
    assert np.abs(closure_residual(other, traj.theta, traj.position, traj.orientation)).max() > 0.5
    with pytest.raises(ProblemFileError, match=r"does not belong to platform 'custom'.*leg \d's rod"):
        check_trajectory(other, traj)
    bad = TrajectoryTable(
        traj.t[::-1].copy(), traj.position, traj.orientation, traj.theta, traj.omega, traj.alpha
    )
    with pytest.raises(ProblemFileError, match="time must increase"):
        figure(PAPER, bad)
    theta = np.array(traj.theta)
    theta[5, 2] = np.nan
    nan = TrajectoryTable(traj.t, traj.position, traj.orientation, theta, traj.omega, traj.alpha)
    with pytest.raises(ProblemFileError, match="sample 5 .* not finite"):
        figure(PAPER, nan)


def test_import_rss_plan_does_not_load_plotly():
    code = (
        "import sys, rss_plan, rss_plan.rigs.scene, rss_plan.io; "
        "print(json.dumps([m for m in ('plotly', 'matplotlib') if m in sys.modules]))"
    )
    out = subprocess.run(
        [sys.executable, "-c", "import json; " + code], capture_output=True, text=True, check=True
    ).stdout
    assert json.loads(out) == []


# ---------------------------------------------------------------------------
# GIF
# ---------------------------------------------------------------------------
def test_gif_frames_play_at_real_time(tmp_path):
    from PIL import Image

    from rss_plan.plots.animation import GifOptions, rig_animation

    traj = _trajectory(PAPER, duration=1.0)
    out = rig_animation(PAPER, traj, tmp_path / "rig.gif", gif=GifOptions(fps=12))
    chosen = decimate(traj.t, max_frames=12 * 6 + 1, max_fps=12)
    with Image.open(out) as gif:
        assert gif.n_frames == len(chosen.index)
        assert gif.info["duration"] == pytest.approx(
            1000 * chosen.frame_seconds, abs=10
        )  # GIF delays are in 10 ms
        first = np.asarray(gif.convert("RGB"), dtype=int)
        gif.seek(gif.n_frames // 2)
        middle = np.asarray(gif.convert("RGB"), dtype=int)
    assert (np.abs(first - middle).sum(axis=2) > 0).sum() > 50  # the rig moved
    assert out.stat().st_size < 1_000_000


# ---------------------------------------------------------------------------
# a real browser
# ---------------------------------------------------------------------------
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def _browser_or_skip():
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing under CI (.ci/run installs Debian's chromium)")
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("playwright is not installed (it is in the test extra)")
    return sync_playwright


def _centre(png: bytes) -> np.ndarray:
    import io

    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    h, w, _ = image.shape
    return image[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4]


def test_html_in_headless_chromium_offline(tmp_path):
    sync_playwright = _browser_or_skip()
    traj = _trajectory(PAPER, duration=2.0)
    fig = figure(PAPER, traj, path=traj.position, zone=zone_surfaces(PAPER, points=30))
    html = write_html(fig, tmp_path / "view.html")
    expected = len(decimate(traj.t).index)
    errors, requests = [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
        try:
            context = browser.new_context(offline=True, viewport={"width": 1100, "height": 800})
            page = context.new_page()
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(html.as_uri())
            page.wait_for_function(
                "() => { const d = document.querySelector('.plotly-graph-div');"
                " return d && d._fullLayout && d._fullLayout.scene && d._fullLayout.scene._scene"
                " && document.querySelector('.gl-container canvas'); }",
                timeout=60_000,
            )
            page.wait_for_timeout(1500)
            webgl = page.evaluate(
                "() => { const c = document.querySelector('.gl-container canvas');"
                " const g = c.getContext('webgl') || c.getContext('experimental-webgl');"
                " return !!g && c.width > 0 && c.height > 0; }"
            )
            frames = page.evaluate(
                "() => document.querySelector('.plotly-graph-div')._transitionData._frames.length"
            )
            before = page.screenshot(path=str(tmp_path / "before.png"))
            page.get_by_text("Play (real time)").click()
            page.wait_for_function(
                "() => { const f = document.querySelector('.plotly-graph-div')._fullLayout._currentFrame;"
                " return f !== undefined && f !== null && f !== '0'; }",
                timeout=30_000,
            )
            page.wait_for_timeout(500)
            after = page.screenshot(path=str(tmp_path / "after.png"))
            current = page.evaluate(
                "() => document.querySelector('.plotly-graph-div')._fullLayout._currentFrame"
            )
        finally:
            browser.close()
    assert errors == []
    assert all(u.startswith(("file:", "data:", "blob:")) for u in requests), requests
    assert webgl
    centre = _centre(before)
    dark = (centre.sum(axis=2) < 450).mean()  # legs, rods, shafts and labels
    assert len(np.unique(centre.reshape(-1, 3), axis=0)) > 50 and dark > 0.002, (
        dark,
        "the 3D scene looks blank",
    )
    assert frames == expected
    assert int(current) > 0
    changed = (np.abs(_centre(after) - centre).sum(axis=2) > 30).mean()
    assert changed > 0.001, "pressing play did not change the picture"


# ---------------------------------------------------------------------------
# rss-plan view
# ---------------------------------------------------------------------------
def _trajectory_csv(tmp_path: Path, platform: Platform = PAPER, name: str = "traj.csv") -> Path:
    return write_trajectory_csv(tmp_path / name, _trajectory(platform))


def test_cli_view_pose_trajectory_gif_and_repair(tmp_path, capsys):
    out = tmp_path / "pose.html"
    assert main(["view", str(PROBLEMS / "paper_spiral.toml"), "--out", str(out)]) == 0
    assert "one pose" in capsys.readouterr().out and out.stat().st_size > 1_000_000
    text = out.read_text()
    assert (
        "operating zone at roll, pitch, yaw" in text
        and "task path" in text
        and '<script src="http' not in text
    )

    traj = _trajectory_csv(tmp_path)
    out = tmp_path / "anim.html"
    gif = tmp_path / "anim.gif"
    assert (
        main(
            [
                "view",
                str(PROBLEMS / "paper_spiral.toml"),
                "--trajectory",
                str(traj),
                "--out",
                str(out),
                "--gif",
                str(gif),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert f"({len(decimate(np.arange(2001) / 1000).index)} frames" in printed
    assert gif.stat().st_size > 0 and "Play (real time)" in out.read_text()

    repaired = tmp_path / "repaired.csv"
    problem = PROBLEMS / "repair_helix_above.toml"
    assert main(["repair", str(problem), "--out", str(repaired)]) == 0
    capsys.readouterr()
    out = tmp_path / "repair.html"
    assert main(["view", str(problem), "--repair", str(repaired), "--out", str(out), "--no-zone"]) == 0
    assert "task path violated: leg" in capsys.readouterr().out
    text = out.read_text()
    assert "repaired path" in text and "violated: leg" in text


def test_cli_view_builds_the_figure_it_writes():
    from rss_plan.cli.view import build_figure
    from rss_plan.problem import load_problem

    problem = load_problem(PROBLEMS / "repair_helix_above.toml")
    fig = build_figure(problem, zone=False)
    task = _trace(fig.data, "task path")
    violated = next(t for t in fig.data if t.name.startswith("violated:"))
    marked = np.isfinite(np.asarray(violated.z, dtype=float))
    # the violated stretch is the top of the helix, above the zone (z from about 278 mm up)
    assert marked.any() and np.asarray(task.z)[marked].min() > 270.0
    assert not ik(problem.platform, _points(task)[marked][::20]).feasible.any()
    assert ik(problem.platform, _points(task)[~marked][::20]).feasible.all()


def test_cli_view_bad_inputs(tmp_path, capsys):
    problem = str(PROBLEMS / "paper_spiral.toml")
    good = _trajectory_csv(tmp_path)
    lines = good.read_text().splitlines()
    header = lines[0].split(",")

    missing = tmp_path / "missing.csv"
    drop = header.index("theta_3")
    missing.write_text(
        "\n".join(",".join(c for k, c in enumerate(line.split(",")) if k != drop) for line in lines) + "\n"
    )
    nan = tmp_path / "nan.csv"
    row = lines[7].split(",")
    row[TRAJECTORY_COLUMNS.index("z")] = "nan"
    nan.write_text("\n".join([*lines[:7], ",".join(row), *lines[8:]]) + "\n")
    other = _trajectory_csv(tmp_path, SMALL, "small.csv")

    cases = [
        (["--trajectory", str(missing)], "missing column 'theta_3'"),
        (["--trajectory", str(nan)], "line 8, column 'z': must be finite"),
        (["--trajectory", str(other)], "does not belong to platform 'paper'"),
        (["--trajectory", str(tmp_path / "absent.csv")], "cannot read file"),
        (["--gif", str(tmp_path / "a.gif")], "--gif needs --trajectory"),
        (["--trajectory", str(good), "--max-frames", "1"], "--max-frames must be at least 2"),
    ]
    for extra, message in cases:
        out = tmp_path / "bad.html"
        assert main(["view", problem, "--out", str(out), *extra]) == 2, extra
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err, (extra, err)
        assert not out.exists()


def test_write_views_of_the_demo(tmp_path):
    from rss_plan.cli.view import write_views
    from rss_plan.problem import load_problem

    problem = load_problem(PROBLEMS / "paper_spiral.toml")
    traj = _trajectory(problem.platform, duration=1.0)
    files = write_views(problem, traj, tmp_path, name="spiral")
    assert [f.name for f in files] == ["view.html", "spiral.gif"]
    assert all(f.stat().st_size > 0 for f in files)
