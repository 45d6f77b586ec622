"""The RL libraries people use, run against the environments for a few hundred to a few
thousand steps each (``pip install -e ".[clients]"``; each module is skipped without its
library). Their tier is ``optional``, and ``training`` where they train."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One torch thread: the runs are small, and the machine's cores are the env's."""
    torch = pytest.importorskip("torch")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
