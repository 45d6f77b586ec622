"""The test tiers of the modules whose files belong to other rooms' studies.

Most tests carry their markers (``slow``, ``training``, ``optional``, registered in
``pyproject.toml``) beside them; the physics core's long energy studies and the reproduction of
the paper (a coarse run of every section, shared by the module's tests) are marked here by
name, so that ``make test-fast`` (``-m "not slow and not training"``) stays quick.
"""

from __future__ import annotations

from pathlib import Path

import pytest

#: (test file, test name prefix or "" for every test of the file) -> markers.
_MARKS: dict[tuple[str, str], tuple[str, ...]] = {
    ("test_physics.py", "test_energy_balance["): ("slow",),
    ("test_reproduce.py", ""): ("slow",),
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        for (filename, prefix), marks in _MARKS.items():
            if item.path.name == filename and item.name.startswith(prefix):
                for mark in marks:
                    item.add_marker(getattr(pytest.mark, mark))


@pytest.fixture(scope="session")
def ray_session():
    """One small local Ray for every test that needs one (2 CPUs, no dashboard, a small object
    store), shut down at the end of the session; skips without Ray."""
    pytest.importorskip("ray")
    import ray  # noqa: PLC0415 (optional: after the skip above)

    from vrd_gym.benchmark.backend import init_ray  # noqa: PLC0415 (only where Ray is)

    here = Path(__file__).resolve().parent
    # the workers import the tests' own task functions and the repository's agents package
    started = init_ray(num_cpus=2, object_store_memory=128 * 2**20,
                       python_path=[str(here), str(here.parent)])
    yield ray
    if started is not None:
        ray.shutdown()
