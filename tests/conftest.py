"""Shared fixtures: every test writes Minari datasets into its own temporary root."""

import pytest


@pytest.fixture(autouse=True)
def minari_root(tmp_path_factory, monkeypatch):
    """Point ``MINARI_DATASETS_PATH`` at a fresh temporary directory."""
    root = tmp_path_factory.mktemp("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root
