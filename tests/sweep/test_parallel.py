"""smarig.parallel: the same results from this process, joblib's pool and Dask."""

from __future__ import annotations

import pytest

from smarig.parallel import BackendError, DaskBackend, open_backend

ITEMS = [list(range(n)) for n in range(12)]


def test_serial_and_joblib_give_every_result_once():
    with open_backend(jobs=1) as be:
        assert be.workers == 1 and be.describe() == "this process"
        serial = list(be.map_unordered(len, ITEMS))
    assert serial == list(range(12))
    with open_backend(jobs=2) as be:
        assert be.workers == 2 and "joblib" in be.describe()
        assert sorted(be.map_unordered(len, ITEMS)) == serial


@pytest.mark.parametrize("kw, match", [({"jobs": 0}, "--jobs"),
                                       ({"dask": "myhost:8786"}, "tcp://HOST:8786")])
def test_bad_backends_are_refused(kw, match):
    with pytest.raises(BackendError, match=match):
        open_backend(**kw)


@pytest.mark.slow
def test_dask_by_scheduler_address_and_an_unreachable_one():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        with open_backend(dask=cluster.scheduler_address) as be:
            assert be.workers == 2 and cluster.scheduler_address in be.describe()
            assert sorted(be.map_unordered(len, ITEMS)) == list(range(12))
    with pytest.raises(BackendError, match="cannot reach the scheduler"):
        DaskBackend("tcp://127.0.0.1:9", timeout_s=2)
