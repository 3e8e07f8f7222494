"""Shared fixtures: every test writes Minari datasets into its own temporary root.

Modules that build learners directly opt into ``one_torch_thread`` with
``pytestmark = pytest.mark.usefixtures("one_torch_thread")``.
"""

import pytest


@pytest.fixture(autouse=True)
def minari_root(tmp_path_factory, monkeypatch):
    """Point ``MINARI_DATASETS_PATH`` at a fresh temporary directory."""
    root = tmp_path_factory.mktemp("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


@pytest.fixture(scope="module")
def one_torch_thread():
    """Torch on one thread for the module, as ``train_offline`` runs its learners."""
    from baselines.torch_threads import torch_on_threads

    with torch_on_threads(1):
        yield
