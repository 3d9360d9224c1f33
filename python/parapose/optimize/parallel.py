"""Population evaluation, in process or on a Dask cluster.

The optimisers (:mod:`parapose.identify`, :mod:`parapose.tune`) evaluate a whole population in one call:
``function(X) -> F`` with ``X`` of shape ``(n, d)`` (one candidate a row) and ``F`` of shape ``(n,)`` or
``(n, m)``. In process that is one call to the Rust batch, which already uses every core. On a cluster the
rows are split into contiguous chunks, one call per chunk, and the results are put back in row order.

The contract that makes a Dask run equal to an in-process run for the same seed: a row's result depends
only on that row (and on the function's fixed arguments), never on which other rows share its call. The
batch simulator and the batch actuator responses keep it (their random streams are per run, not per call).

``function`` must be picklable for Dask: a module-level function, or :func:`functools.partial` of one.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ParaposeError

__all__ = ["ClusterError", "cluster", "evaluate_population"]

PopulationFunction = Callable[[NDArray[np.float64]], NDArray[np.float64]]


class ClusterError(ParaposeError, RuntimeError):
    """Dask is not installed, the scheduler cannot be reached, or the cluster arguments are wrong."""


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as error:  # pragma: no cover - depends on the environment
        raise ClusterError(
            "--dask/--workers need Dask's distributed scheduler: pip install 'parapose[dask]'"
        ) from error
    return distributed


@contextlib.contextmanager
def cluster(address: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """Yield a Dask client, or ``None`` for in-process evaluation.

    ``address`` connects to a running scheduler (``tcp://host:8786``); ``workers`` starts a local cluster
    of that many single-threaded worker processes for the duration of the block. Neither: ``None``.
    """
    if address is not None and workers is not None:
        raise ClusterError("give either a scheduler address (--dask) or a worker count (--workers), not both")
    if address is None and workers is None:
        yield None
        return
    distributed = _import_distributed()
    if workers is not None:
        if workers < 1:
            raise ClusterError(f"--workers must be at least 1, got {workers}")
        with (
            distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            ) as local,
            distributed.Client(local) as client,
        ):
            yield client
        return
    try:
        client = distributed.Client(address, timeout="10s")
    except (OSError, TimeoutError) as error:
        raise ClusterError(f"cannot reach the Dask scheduler at {address!r}: {error}") from error
    with client:
        yield client


def _chunk_count(client: Any, rows: int) -> int:
    workers = len(client.scheduler_info().get("workers", {})) or 1
    return max(1, min(rows, workers))


def evaluate_population(
    function: PopulationFunction, X: NDArray[np.float64], client: Any = None
) -> NDArray[np.float64]:
    """Evaluate ``function`` on the rows of ``X`` (shape ``(n, d)``), on ``client``'s workers if given.

    Returns what ``function(X)`` returns in process: an array whose first axis has ``n`` rows, in the
    order of ``X``.
    """
    X = np.ascontiguousarray(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"a population is a 2-D array (candidates x variables), got shape {X.shape}")
    if client is None or X.shape[0] == 0:
        return np.asarray(function(X))
    chunks = np.array_split(X, _chunk_count(client, X.shape[0]))
    futures = client.map(function, chunks, pure=False)
    results = [np.asarray(part) for part in client.gather(futures)]
    return np.concatenate(results, axis=0)
