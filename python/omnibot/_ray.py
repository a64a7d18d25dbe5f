"""Ray as a ``concurrent.futures.Executor``, for ``sweep(..., executor=RayExecutor())``."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any


class RayExecutor(Executor):
    """Submits each call as a Ray task on the cluster ``ray.init`` connected to (or a local one
    started on first use); its result comes back as a ``concurrent.futures.Future``.

    What a sweep sends is plain data (the scene's text, the parameters' paths and values, a
    seed), so no native object is pickled. ``num_cpus`` is what each task reserves.
    """

    def __init__(self, num_cpus: float = 1.0) -> None:
        import ray  # imported here: Ray is an optional dependency (``pip install "omnibot[ray]"``)

        self._ray = ray
        self._num_cpus = num_cpus
        # One remote function per Python function, registered once.
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._ray.remote(num_cpus=self._num_cpus)(fn)
            self._remote[fn] = remote
        return remote.remote(*args, **kwargs).future()
