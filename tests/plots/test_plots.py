"""The figures draw what they are given: importing them keeps the application's backend; the CLI asks for
files."""

import subprocess
import sys

import numpy as np

from rss_plan import Platform
from rss_plan.planning.repair import RepairSpec, repair_poses
from rss_plan.planning.repair.figure_data import repair_figure_data


def test_import_leaves_the_backend_alone():
    code = (
        "import matplotlib; matplotlib.use('svg'); import rss_plan.plots.repair, rss_plan.plots.trajectory; "
        "print(matplotlib.get_backend()); rss_plan.plots.use_file_backend(); print(matplotlib.get_backend())"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert [b.lower() for b in done.stdout.split()] == ["svg", "agg"]


def test_repair_figure_data_is_the_ik_of_both_paths(tmp_path):
    from rss_plan import ik
    from rss_plan.plots.repair import repair_figures

    z = np.linspace(270.0, 295.0, 6)
    task = np.stack([z - 270, 0 * z, z], axis=1)
    result = repair_poses(
        Platform.paper(), task, spec=RepairSpec(free=("z",), fixed_endpoints=False), interpolate=False
    )
    data = repair_figure_data(result, Platform.paper(), step=5.0)
    np.testing.assert_array_equal(data.task_feasible, ik(Platform.paper(), task).feasible)
    np.testing.assert_allclose(data.last_theta, ik(Platform.paper(), result.last_positions).theta)
    # the zone holds both paths in x and y, with 30 mm to spare in z
    assert data.zone.x[0] <= task[:, 0].min() and data.zone.x[-1] >= task[:, 0].max()
    assert data.zone.z[0] <= task[:, 2].min() - 30 and data.zone.z[-1] >= task[:, 2].max() + 30
    files = repair_figures(result, data, tmp_path, name="t")
    assert [f.name for f in files] == ["t_repair_paths.png", "t_repair_deviation.png", "t_repair_angles.png"]
    assert all(f.stat().st_size > 10_000 for f in files)


def test_save_returns_the_file_it_wrote(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rss_plan.plots._figure import save

    for name, written in (("a.png", "a.png"), ("b", "b.png"), ("c.svg", "c.svg"), ("d.e/f", "d.e/f.png")):
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1])
        path = save(fig, tmp_path / name)
        assert path == tmp_path / written and path.is_file()


def test_save_and_the_zone_file_refuse_a_folder(tmp_path):
    """A folder given as the file: '.png' or '.npz' added to it wrote a file beside the folder."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pytest

    from rss_plan.analysis.workspace import operating_zone
    from rss_plan.io import write_zone_npz
    from rss_plan.plots._figure import save

    for folder in (tmp_path, f"{tmp_path / 'new'}/"):
        fig, _ = plt.subplots()
        with pytest.raises(ValueError, match="is a folder; give a file name"):
            save(fig, folder)
        assert not plt.fignum_exists(fig.number)
        zone = operating_zone(Platform.paper(), x=(0, 0), y=(0, 0), z=(250, 251), step=1.0)
        with pytest.raises(ValueError, match="is a folder; give a file name"):
            write_zone_npz(folder, zone)
    assert sorted(p.name for p in tmp_path.parent.iterdir() if p.name.startswith(tmp_path.name)) == [
        tmp_path.name
    ]
