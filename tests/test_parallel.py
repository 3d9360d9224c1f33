"""Population evaluation: in process and on a Dask cluster give the same rows in the same order."""

from __future__ import annotations

import numpy as np
import pytest

from parapose.optimize.parallel import ClusterError, cluster, evaluate_population


def _row_norms(X: np.ndarray) -> np.ndarray:
    return np.stack([np.linalg.norm(X, axis=1), X[:, 0]], axis=1)


def test_in_process_is_one_call() -> None:
    calls: list[int] = []

    def counted(X: np.ndarray) -> np.ndarray:
        calls.append(X.shape[0])
        return X[:, 0]

    out = evaluate_population(counted, np.arange(12.0).reshape(6, 2))
    assert calls == [6]
    np.testing.assert_array_equal(out, np.arange(0.0, 12.0, 2.0))


def test_dask_local_cluster_matches_in_process_row_order() -> None:
    X = np.random.default_rng(3).normal(size=(7, 3))
    with cluster(workers=2) as client:
        assert client is not None
        on_cluster = evaluate_population(_row_norms, X, client)
    np.testing.assert_array_equal(on_cluster, _row_norms(X))


def test_population_must_be_two_dimensional() -> None:
    with pytest.raises(ValueError, match="2-D"):
        evaluate_population(_row_norms, np.zeros(3))


def test_cluster_arguments_are_checked() -> None:
    with pytest.raises(ClusterError, match="not both"), cluster("tcp://127.0.0.1:1", 2):
        pass
    with pytest.raises(ClusterError, match="at least 1"), cluster(workers=0):
        pass
    with cluster() as client:
        assert client is None
