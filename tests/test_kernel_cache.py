"""The serial and parallel dispatchers of one kernel keep separate numba disk-cache entries.

numba names a cached function by its qualified name and first line, not by its
flags: two dispatchers of one Python function share a cache file, and the
serial kernel then loads the parallel code (or the reverse).
"""

import numpy as np
import pytest

from rss_plan import Platform, ik
from rss_plan._kernels import fk as fk_kernels
from rss_plan._kernels import ik as ik_kernels
from rss_plan._kernels import parallel_twin

PAIRS = [(ik_kernels.ik_serial, ik_kernels.ik_parallel), (fk_kernels.fk_serial, fk_kernels.fk_parallel)]


@pytest.mark.parametrize("serial, parallel", PAIRS)
def test_serial_and_parallel_kernels_have_their_own_cache_names(serial, parallel):
    assert serial.py_func.__qualname__ != parallel.py_func.__qualname__
    assert serial.py_func.__code__ is parallel.py_func.__code__  # the same body
    assert not serial.targetoptions.get("parallel") and parallel.targetoptions.get("parallel")


def test_the_twin_is_the_same_function_under_another_name():
    def f(a, b=2):
        return a * b

    g = parallel_twin(f)
    assert g.__qualname__ == f.__qualname__ + "_parallel" and g(3) == f(3) == 6


def test_serial_and_parallel_ik_agree():
    rng = np.random.default_rng(4)
    pos = np.column_stack(
        [rng.uniform(-30, 30, 3000), rng.uniform(-30, 30, 3000), rng.uniform(240, 285, 3000)]
    )
    big = ik(Platform.paper(), pos)  # 3000 >= the parallel threshold
    small = np.concatenate([ik(Platform.paper(), pos[k : k + 500]).theta for k in range(0, 3000, 500)])
    np.testing.assert_array_equal(big.theta, small)
