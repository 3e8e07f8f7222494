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


# -- the count of deselected tests, which pytest-xdist's summary line leaves out ------
# Under ``-n N`` each worker collects (and deselects) on its own, and the controller's
# last line says nothing of the ``expensive`` tests that ``-m 'not expensive'`` left out.
# The workers send their count back; the controller prints it as one line.


def pytest_deselected(items):
    """In an xdist worker, count what ``-m`` / ``-k`` deselected for the controller."""
    import os

    if os.environ.get("PYTEST_XDIST_WORKER"):
        global _DESELECTED_HERE
        _DESELECTED_HERE += len(items)


_DESELECTED_HERE = 0
_DESELECTED_BY_WORKERS: list[int] = []


def pytest_sessionfinish(session):
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:  # an xdist worker
        workeroutput["deselected"] = _DESELECTED_HERE


@pytest.hookimpl(optionalhook=True)  # an xdist hook: no error where xdist is missing
def pytest_testnodedown(node, error):
    """In the xdist controller: each worker's count (all collect the same tests)."""
    _DESELECTED_BY_WORKERS.append(node.workeroutput.get("deselected", 0))


def pytest_terminal_summary(terminalreporter, config):
    if _DESELECTED_BY_WORKERS and max(_DESELECTED_BY_WORKERS):
        options = [
            (flag, config.getoption(name)) for flag, name in (("-m", "markexpr"), ("-k", "keyword"))
        ]
        how = ", ".join(f"{flag} {value!r}" for flag, value in options if value)
        terminalreporter.write_line(
            f"{max(_DESELECTED_BY_WORKERS)} deselected ({how}; `pytest -m expensive` runs "
            "the expensive tests)"
        )
