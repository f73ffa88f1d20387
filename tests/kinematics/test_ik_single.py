"""The single-pose path of ``ik`` (plain numbers, no pose batch) gives the batch path's results exactly."""

from __future__ import annotations

import numpy as np
import pytest

from rss_plan import Platform, ik
from rss_plan.kinematics.core import _one_pose


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_one_pose_of_numbers_equals_a_batch_of_one_bit_for_bit(method):
    p = Platform.paper()
    rng = np.random.default_rng(3)
    for k in range(300):
        x = rng.uniform([-150, -150, 150], [150, 150, 330]).tolist()
        o = rng.uniform(-0.6, 0.6, 3).tolist()
        if k % 25 == 0:
            x[k % 3] = float("nan")  # NON_FINITE, as in a batch
        for pos, rpy in (
            (x, o),
            (tuple(x), None),
            (np.array(x), np.array(o)),
            ([int(v) if v == v else v for v in x], o),
        ):
            assert _one_pose(pos, rpy) is not None
            one = ik(p, pos, rpy, method=method)
            batch = ik(
                p,
                np.array([pos], dtype=float),
                None if rpy is None else np.array([rpy], dtype=float),
                method=method,
            )
            assert one.theta.shape == (6,) and one.status.dtype == np.int8
            np.testing.assert_array_equal(one.theta, batch.theta[0])
            np.testing.assert_array_equal(one.status, batch.status[0])
            np.testing.assert_array_equal(one.closure_margin, batch.closure_margin[0])


@pytest.mark.parametrize(
    "positions, orientation",
    [
        (["1", 2, 250], None),  # strings: the batch path refuses them
        ([True, 0, 250], None),
        ([0, 0, 250], [0.0, 0.0, 0.0, 1.0]),  # a quaternion
        ([0, 0, 250], np.eye(3)),
        ([10**400, 0, 250], None),  # beyond a float
        ([[0, 0, 250]], None),
    ],
)
def test_anything_but_plain_numbers_takes_the_batch_path(positions, orientation):
    assert _one_pose(positions, orientation) is None


def test_bad_single_poses_get_the_batch_paths_errors():
    p = Platform.paper()
    with pytest.raises(ValueError, match="expected positions as numbers"):
        ik(p, ["1", 2, 250])
    with pytest.raises(ValueError, match="expected orientation of shape"):
        ik(p, [0, 0, 250], [1.0, 2.0])
