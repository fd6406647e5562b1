"""kernel_scope: single-threaded BLAS and small pages inside the call, the process's own
settings back after it (also after an error)."""

from __future__ import annotations

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from pgm.infer.kernel_scope import _hugepage_switch, kernel_scope


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


@pytest.mark.parametrize("before", [True, False])
def test_kernel_scope_sets_and_restores_both_settings(before):
    switch = _hugepage_switch()
    assert switch is not None  # the numpy this project pins has the switch
    original = switch(before)
    try:
        threads = _blas_threads()
        with kernel_scope():
            assert switch(False) is False  # inside: no huge pages (reading sets it again)
            assert all(n == 1 for n in _blas_threads())
            a = np.ones((600, 1000))  # 4.8 MB: above numpy's huge-page threshold
            assert float(a.sum()) == 600_000.0
        assert switch(before) is before
        assert _blas_threads() == threads
        with pytest.raises(ZeroDivisionError), kernel_scope():
            _ = 1 / 0
        assert switch(before) is before
    finally:
        switch(original)


def test_kernel_scope_without_the_blas_limit_leaves_the_threads_alone():
    threads = _blas_threads()
    switch = _hugepage_switch()
    with kernel_scope(limit_blas=False):
        assert _blas_threads() == threads
        original = switch(False)
        assert original is False  # huge pages are still off inside
