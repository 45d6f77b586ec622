"""Where the benchmark's independent pieces of work run: on this process, or as Ray tasks.

Everything heavy in the benchmark is a list of independent tasks: batches of landings of one
policy on one case (:func:`~vrd_gym.benchmark.evaluate`), the oracle's optimisations
(:func:`~vrd_gym.benchmark.oracle_suite`), chunks of a parameter map (the reproduction's
Figure 11 and rollout maps). A backend runs such a list and gives the results back in the
order of the tasks::

    backend = make_backend("ray", address=None)     # a local Ray; an address for a cluster
    results = backend.map(simulate_chunk, [(chunk, 1e-5) for chunk in chunks])

``map(fn, tasks)`` calls ``fn(*task)`` for every task. :class:`LocalBackend` does so in a loop,
in this process; :class:`RayBackend` submits every task at once as a Ray task (one CPU each)
and collects the results. A task's result depends only on its arguments (every landing keeps
its own seed), so both give the same results, bit for bit; a caller that splits its work into
tasks splits it the same way whichever backend runs them.

``fn`` must be a module-level function (a Ray worker imports it by name) and the tasks'
arguments picklable; an argument object that several tasks share (a policy, say) is shipped
once (Ray's object store) rather than with every task.

Ray is an optional dependency (the ``ray`` extra): it is imported when a :class:`RayBackend`
first runs something, never by the rest of the package.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, TypeVar

__all__ = [
    "BACKENDS",
    "WORKER_ENV",
    "Backend",
    "LocalBackend",
    "RayBackend",
    "init_ray",
    "make_backend",
]

R = TypeVar("R")

#: The backends' names, as ``--backend`` takes them.
BACKENDS: tuple[str, ...] = ("local", "ray")

#: Environment of a Ray worker: one thread per task (a task holds one CPU; the results do not
#: depend on the thread count, see ``vrd_gym.physics.threads``).
WORKER_ENV: dict[str, str] = {"VRD_GYM_THREADS": "1", "OMP_NUM_THREADS": "1",
                              "MKL_NUM_THREADS": "1"}

#: The folder holding the package this process imported (a checkout's root): the workers of a
#: local Ray import the same one.
_PACKAGE_PARENT = str(Path(__file__).resolve().parents[2])

#: Types whose values are cheap to ship with every task (never put in the object store).
_SMALL = (int, float, bool, str, bytes, type(None))


class Backend:
    """Runs lists of independent tasks: ``map(fn, tasks)`` is ``[fn(*t) for t in tasks]``."""

    name = "backend"

    def map(self, fn: Callable[..., R], tasks: Iterable[Sequence[Any]], *,
            progress: Callable[[int, int], None] | None = None) -> list[R]:
        """``fn(*task)`` of every task, in the order of the tasks. ``progress(done, total)``
        is called as tasks finish."""
        raise NotImplementedError

    @property
    def workers(self) -> int:
        """How many tasks run at once."""
        return 1

    def close(self) -> None:
        """Release what the backend started (nothing for the local one)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LocalBackend(Backend):
    """Every task in this process, one after the other."""

    name = "local"

    def map(self, fn: Callable[..., R], tasks: Iterable[Sequence[Any]], *,
            progress: Callable[[int, int], None] | None = None) -> list[R]:
        tasks = [tuple(t) for t in tasks]
        out: list[R] = []
        for i, task in enumerate(tasks):
            out.append(fn(*task))
            if progress is not None:
                progress(i + 1, len(tasks))
        return out


class RayBackend(Backend):
    """Every task a Ray task holding one CPU.

    Args:
        address: a running cluster (``"auto"``, ``"HOST:6379"`` or ``"ray://HOST:10001"``);
            None starts a local Ray on this machine (unless this process is already connected
            to one, which is then used).
        num_cpus: CPUs of a local Ray (default: the machine's); ignored with an address.
        object_store_memory: bytes of a local Ray's object store (default: Ray's choice).
        runtime_env: Ray's runtime environment of the tasks (``{"py_modules": [...]}`` to ship
            the package to a cluster that lacks it, say); see :func:`init_ray`.

    Ray starts on the first :meth:`map` and :meth:`close` shuts down a Ray this backend
    started (a Ray it found connected, or a cluster, stays).
    """

    name = "ray"

    def __init__(self, address: str | None = None, *, num_cpus: int | None = None,
                 object_store_memory: int | None = None,
                 runtime_env: dict[str, Any] | None = None):
        if importlib.util.find_spec("ray") is None:
            raise ImportError("the ray backend needs Ray: pip install 'vrd-gym[ray]' (or "
                              "'ray[tune]')")
        if num_cpus is not None and num_cpus < 1:
            raise ValueError(f"num_cpus = {num_cpus!r} must be at least 1")
        if object_store_memory is not None and object_store_memory < 2**20:
            raise ValueError(f"object_store_memory = {object_store_memory!r} must be at least "
                             "1 MiB (in bytes)")
        self.address = address
        self.num_cpus = num_cpus
        self.object_store_memory = object_store_memory
        self.runtime_env = dict(runtime_env or {})
        self._started = False
        self._remote: dict[Callable[..., Any], Any] = {}

    def _ray(self) -> Any:
        if init_ray(self.address, num_cpus=self.num_cpus,
                    object_store_memory=self.object_store_memory,
                    runtime_env=self.runtime_env) is not None:
            self._started = True
        # Ray is an optional dependency (the ray extra): imported when a task first runs
        import ray  # noqa: PLC0415

        return ray

    @property
    def workers(self) -> int:
        ray = self._ray()
        return max(int(ray.cluster_resources().get("CPU", 1)), 1)

    def map(self, fn: Callable[..., R], tasks: Iterable[Sequence[Any]], *,
            progress: Callable[[int, int], None] | None = None) -> list[R]:
        tasks = [tuple(t) for t in tasks]
        if not tasks:
            return []
        ray = self._ray()
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = ray.remote(num_cpus=1)(fn)
        # an argument object several tasks share goes into the object store once
        uses: dict[int, int] = {}
        for task in tasks:
            for a in task:
                if not isinstance(a, _SMALL):
                    uses[id(a)] = uses.get(id(a), 0) + 1
        refs: dict[int, Any] = {}
        futures = []
        for task in tasks:
            args = []
            for a in task:
                if uses.get(id(a), 0) > 1:
                    if id(a) not in refs:
                        refs[id(a)] = ray.put(a)
                    args.append(refs[id(a)])
                else:
                    args.append(a)
            futures.append(remote.remote(*args))
        if progress is not None:
            pending = list(futures)
            while pending:
                _, pending = ray.wait(pending, num_returns=1)
                progress(len(futures) - len(pending), len(futures))
        # a task's exception is raised here, as an instance of its own type
        return list(ray.get(futures))

    def close(self) -> None:
        if self._started:
            # Ray is an optional dependency (the ray extra), imported when it was started
            import ray  # noqa: PLC0415

            ray.shutdown()
            self._started = False
        self._remote.clear()


def init_ray(address: str | None = None, *, num_cpus: int | None = None,
             object_store_memory: int | None = None,
             runtime_env: dict[str, Any] | None = None,
             python_path: Sequence[str] = ()) -> Any:
    """Connect this process to Ray unless it is already: the cluster at ``address``, or a local
    Ray of ``num_cpus`` CPUs (default: the machine's) and ``object_store_memory`` bytes
    (default: Ray's choice), without the dashboard. The tasks' environment is
    ``runtime_env`` with the one-thread variables of :data:`WORKER_ENV`; a local Ray's workers
    also get the folder of this process's package and ``python_path`` on their
    ``PYTHONPATH`` (so that they import the same code). Returns the ``ray`` module if this
    call started or connected it, None if it was connected already."""
    # Ray is an optional dependency (the ray extra): imported when it is first needed
    import ray  # noqa: PLC0415

    if ray.is_initialized():
        return None
    env = dict(runtime_env or {})
    env_vars = {**WORKER_ENV, **dict(env.get("env_vars") or {})}
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                              "configure_logging": False}
    if address is None:
        paths = [*python_path, _PACKAGE_PARENT]
        old = env_vars.get("PYTHONPATH", os.environ.get("PYTHONPATH", ""))
        paths += [p for p in old.split(os.pathsep) if p]
        env_vars["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(paths))
        kwargs["num_cpus"] = num_cpus
        if object_store_memory is not None:
            kwargs["object_store_memory"] = int(object_store_memory)
    env["env_vars"] = env_vars
    ray.init(address=address, runtime_env=env, **kwargs)
    return ray


def make_backend(name: str = "local", *, address: str | None = None,
                 num_cpus: int | None = None, object_store_memory: int | None = None
                 ) -> Backend:
    """The backend called ``name`` (:data:`BACKENDS`). ``address``, ``num_cpus`` and
    ``object_store_memory`` are Ray's (see :class:`RayBackend`); an address without the ray
    backend is an error. ``VRD_GYM_RAY_NUM_CPUS`` sets ``num_cpus`` of a local Ray when not
    given."""
    if name not in BACKENDS:
        raise ValueError(f"backend = {name!r} is not one of {', '.join(BACKENDS)}")
    if name == "local":
        if address is not None:
            raise ValueError(f"address = {address!r} needs the ray backend (--backend ray)")
        return LocalBackend()
    if num_cpus is None and os.environ.get("VRD_GYM_RAY_NUM_CPUS"):
        text = os.environ["VRD_GYM_RAY_NUM_CPUS"]
        try:
            num_cpus = int(text)
        except ValueError:
            raise ValueError(f"VRD_GYM_RAY_NUM_CPUS = {text!r} must be a whole number >= 1"
                             ) from None
    return RayBackend(address, num_cpus=num_cpus, object_store_memory=object_store_memory)
