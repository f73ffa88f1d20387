"""The vestibular model against its transfer functions, built independently with scipy.signal."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from rss_plan.cueing.vestibular import CanalModel, OtolithModel, VestibularModel, state_space

DT = 0.01


def _published():
    """The transfer functions written out from the published parameters (module docstring)."""
    otolith = signal.TransferFunction([0.4 * 13.2, 0.4], np.polymul([5.33, 1.0], [0.66, 1.0]))
    canal = signal.TransferFunction(
        [80.0 * 5.73, 0.0, 0.0], np.polymul(np.polymul([80.0, 1.0], [5.73, 1.0]), [0.005, 1.0])
    )
    return otolith, canal


def _inputs(n):
    t = np.arange(n) * DT
    step = np.ones(n)
    multisine = (
        0.7 * np.sin(2 * np.pi * 0.1 * t)
        + 0.4 * np.sin(2 * np.pi * 0.7 * t + 1.0)
        + 0.2 * np.sin(2 * np.pi * 2.3 * t + 2.0)
    )
    return t, step, multisine


@pytest.mark.parametrize("kind", ["step", "multisine"])
def test_responses_equal_the_transfer_functions(kind):
    t, step, multisine = _inputs(3000)
    u = step if kind == "step" else multisine
    otolith, canal = _published()
    model = VestibularModel()
    f_in = np.column_stack([u, -2.0 * u, 0.5 * u])
    w_in = np.column_stack([0.3 * u, u, -u])
    felt_f, felt_w = model.response(f_in, w_in, DT)
    for col in range(3):
        _, ref_f, _ = signal.lsim(otolith, f_in[:, col], t, interp=False)
        _, ref_w, _ = signal.lsim(canal, w_in[:, col], t, interp=False)
        assert np.max(np.abs(felt_f[:, col] - ref_f)) <= 0.01 * np.max(np.abs(ref_f))
        assert np.max(np.abs(felt_w[:, col] - ref_w)) <= 0.01 * np.max(np.abs(ref_w))


def test_frequency_response_of_the_state_space():
    otolith, canal = _published()
    w = np.logspace(-2, 2, 30)
    for organ, ref in ((OtolithModel(), otolith), (CanalModel(), canal)):
        A, B, C, D = state_space(*organ.transfer_function())
        mine = np.array([(C @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, B) + D)[0, 0] for x in w])
        _, theirs = signal.freqresp(ref, w)
        assert np.allclose(mine, theirs, rtol=1e-9, atol=1e-12)


def test_steady_state_gains():
    felt_f, felt_w = VestibularModel().response(np.ones((20000, 3)), np.ones((20000, 3)), 0.05)
    assert felt_f[-1] == pytest.approx([0.4] * 3, rel=1e-3)  # otolith DC gain K
    assert np.all(np.abs(felt_w[-1]) < 0.01)  # canals adapt: a held rate is not felt


def test_bad_input():
    model = VestibularModel()
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        model.response(np.zeros((5, 2)), np.zeros((5, 3)), 0.01)
    with pytest.raises(ValueError, match="finite"):
        model.response(np.full((5, 3), np.nan), np.zeros((5, 3)), 0.01)
    with pytest.raises(ValueError, match="dt"):
        model.discrete(0.0)
    with pytest.raises(ValueError, match="tau_long"):
        OtolithModel(tau_long=-1.0)
    with pytest.raises(ValueError, match="improper"):
        state_space([1.0, 0.0, 0.0], [1.0, 1.0])
