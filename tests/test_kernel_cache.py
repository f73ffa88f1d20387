"""The batch kernels: one compiled specialization each, run on row ranges in threads.

A kernel is a serial ``nogil`` function of a row range; ``_kernels.in_threads``
cuts a large batch into pieces on several threads, and ``_kernels.kernel_input``
passes every input array read-only, so that writable and read-only caller
arrays share one compiled specialization.
"""

import multiprocessing
import threading

import numpy as np
import pytest

from rss_plan import Platform, fk, ik
from rss_plan._kernels import PIECES_PER_THREAD, in_threads, kernel_input, threads
from rss_plan._kernels import fk as fk_kernels
from rss_plan._kernels import ik as ik_kernels


def _poses(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-30, 30, n), rng.uniform(-30, 30, n), rng.uniform(240, 285, n)])


def test_a_batch_in_threads_equals_its_pieces_one_by_one():
    pos = _poses(5000, 4)
    big = ik(Platform.paper(), pos)  # large enough to be cut into pieces on several threads
    small = np.concatenate([ik(Platform.paper(), pos[k : k + 500]).theta for k in range(0, 5000, 500)])
    np.testing.assert_array_equal(big.theta, small)


def test_fk_in_threads_equals_fk_pose_by_pose():
    p = Platform.paper()
    theta = ik(p, _poses(200, 5), np.full((200, 3), 0.05)).theta
    whole = fk(p, theta)
    for j in (0, 77, 199):
        np.testing.assert_array_equal(fk(p, theta[j]).position, whole.position[j])


def test_writable_and_read_only_inputs_share_one_specialization():
    p = Platform.paper()
    pos = _poses(3000, 6)
    frozen = pos.copy()
    frozen.setflags(write=False)
    np.testing.assert_array_equal(ik(p, pos).theta, ik(p, frozen).theta)
    rpy = np.zeros((3000, 3))
    ik(p, pos, rpy)
    ik(p, frozen, rpy[::-1].copy())  # another orientation array, same types
    assert len(ik_kernels.ik_loop.signatures) == 1, ik_kernels.ik_loop.signatures
    fk(p, ik(p, pos[:100]).theta)
    fk(p, np.asarray(ik(p, frozen[:100]).theta))
    assert len(fk_kernels.fk_loop.signatures) == 1, fk_kernels.fk_loop.signatures


def test_kernel_input_is_a_read_only_contiguous_view():
    a = np.arange(12.0).reshape(3, 4)
    v = kernel_input(a)
    assert not v.flags.writeable and v.flags.c_contiguous and a.flags.writeable
    assert np.shares_memory(v, a)
    strided = kernel_input(a[:, ::2])
    assert strided.flags.c_contiguous and not strided.flags.writeable
    np.testing.assert_array_equal(strided, a[:, ::2])


@pytest.mark.parametrize("n, min_rows", [(0, 1), (1, 1), (7, 1), (1000, 1), (1000, 300), (1000, 2000)])
def test_in_threads_covers_every_row_once(n, min_rows):
    hits = np.zeros(n, dtype=np.int64)
    lock = threading.Lock()

    def run(a, b):
        assert b - a >= min(min_rows, n)
        with lock:
            hits[a:b] += 1

    in_threads(run, n, min_rows)
    assert (hits == 1).all()


def test_in_threads_raises_the_error_of_a_piece_after_all_pieces_ran():
    done = []

    def run(a, b):
        done.append(a)
        if a == 0:
            raise ValueError("piece 0 failed")

    with pytest.raises(ValueError, match="piece 0 failed"):
        in_threads(run, 1000, 10)
    pieces = min(threads() * PIECES_PER_THREAD, 100) if threads() > 1 else 1
    assert sorted(done) == [1000 * k // pieces for k in range(pieces)]


def _ik_in_child(queue):
    queue.put(float(np.nansum(ik(Platform.paper(), _poses(5000, 4)).theta)))


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="no fork on this system")
def test_a_forked_child_runs_batches_in_threads_again():
    expected = float(np.nansum(ik(Platform.paper(), _poses(5000, 4)).theta))  # the pool exists now
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_ik_in_child, args=(queue,))
    child.start()
    child.join(120)
    alive = child.is_alive()
    if alive:
        child.kill()
    assert not alive, "the forked child waited for the parent's pool threads"
    assert child.exitcode == 0 and queue.get(timeout=10) == expected
