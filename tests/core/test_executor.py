"""mhhi.executor: inline, process pool and Dask backends give the same (item, result) pairs;
a failing job reports its exception and the others still finish."""
import math
import sys

import pytest

from mhhi.executor import DASK_HINT, DaskExecutor, InlineExecutor, ProcessExecutor, make_executor

ITEMS = [4.0, 9.0, -1.0, 16.0, 2.25]


def _check(pairs):
    got = dict(pairs)
    assert sorted(got) == sorted(ITEMS)  # every job reported once
    assert isinstance(got[-1.0], ValueError) and "math domain error" in str(got[-1.0])
    assert {k: v for k, v in got.items() if k != -1.0} == {4.0: 2.0, 9.0: 3.0, 16.0: 4.0, 2.25: 1.5}
    return {k: (type(v).__name__ if isinstance(v, Exception) else v) for k, v in got.items()}


def test_inline_runs_in_order_and_reports_exceptions():
    ex = make_executor(workers=1)
    assert isinstance(ex, InlineExecutor)
    pairs = list(ex.map(math.sqrt, ITEMS))
    assert [p[0] for p in pairs] == ITEMS
    _check(pairs)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        yield c


def test_process_pool_and_local_cluster_agree(cluster):
    with make_executor(workers=2) as ex:
        assert isinstance(ex, ProcessExecutor)
        pool = _check(ex.map(math.sqrt, ITEMS))
    with make_executor(scheduler=cluster) as ex:
        assert isinstance(ex, DaskExecutor)
        dask = _check(ex.map(math.sqrt, ITEMS))
    assert pool == dask == _check(make_executor(workers=1).map(math.sqrt, ITEMS))


def test_scheduler_address_connects(cluster):
    with make_executor(scheduler=cluster.scheduler_address) as ex:
        assert _check(ex.map(math.sqrt, ITEMS))


def test_bad_worker_count_is_refused_naming_workers():
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            make_executor(workers=bad)


def test_missing_dask_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ImportError) as e:
        make_executor(scheduler="tcp://127.0.0.1:1")
    assert DASK_HINT in str(e.value)
