"""A full disk: refused before exploring, or during the write; one line, nothing left behind.

The real-disk tests mount a small tmpfs as the Minari root, which needs root; without
it they are skipped, and the same code paths are still exercised with a patched
``shutil.disk_usage`` and an episode stream that fails with ``ENOSPC`` mid-write.
"""

import errno
import shutil
import subprocess
import uuid
from collections import namedtuple

import pytest

from pps_explore import PlannerExplorer, make_env
from pps_explore.data import dataset_exists
from pps_explore.data import writer as writer_module
from tests.helpers import run_cli

Usage = namedtuple("Usage", "total used free")


def _leftovers(root) -> list[str]:
    return sorted(p.name for p in root.iterdir()) if root.exists() else []


@pytest.fixture
def tiny_root(tmp_path, monkeypatch):
    """A 2 MB tmpfs as the Minari root (skipped unless mounting works here)."""
    mount = tmp_path / f"tiny-{uuid.uuid4().hex[:6]}"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2M", "tmpfs", str(mount)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root); covered by the patched tests")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(mount))
    yield mount
    subprocess.run(["umount", str(mount)], check=False)


def test_cli_refuses_before_exploring_when_the_dataset_cannot_fit(tiny_root) -> None:
    out = run_cli(
        ["--env", "DoubleIntegrator", "--steps", "1e5", "--no-progress"], tiny_root, timeout=120
    )
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert "not enough free space" in lines[0] and "MB are free" in lines[0]
    assert _leftovers(tiny_root) == []


def test_disk_filling_up_during_the_write(tiny_root, monkeypatch) -> None:
    explorer = PlannerExplorer(make_env("DoubleIntegrator"))
    filler = tiny_root / "filler"

    def fill_disk(ext) -> None:  # after exploring and the size check, the disk fills up
        if explorer.stats.transitions == 20_000:
            filler.write_bytes(b"\0" * (shutil.disk_usage(tiny_root).free - 64 * 1024))

    monkeypatch.setattr(writer_module, "check_free_space", lambda *a, **k: None)
    with pytest.raises(OSError) as info:
        explorer.collect(20_000, "full/di-v0", progress=fill_disk)
    assert info.value.errno == errno.ENOSPC
    assert "filled up while the dataset was written" in str(info.value)
    assert not dataset_exists("full/di-v0")
    assert _leftovers(tiny_root) == ["filler"]  # no staging directory, no namespace dir


def test_preflight_check_with_a_patched_disk(monkeypatch, minari_root) -> None:
    monkeypatch.setattr(shutil, "disk_usage", lambda path: Usage(10**9, 10**9 - 10**5, 10**5))
    explorer = PlannerExplorer(make_env("DoubleIntegrator"))
    with pytest.raises(OSError, match=r"needs about [\d.]+ MB and 0.1 MB are free") as info:
        explorer.collect(3000, "full/patched-v0")
    assert info.value.errno == errno.ENOSPC
    assert not dataset_exists("full/patched-v0")
    assert not any(p.name.startswith(writer_module.STAGING_PREFIX) for p in minari_root.iterdir())


def test_enospc_mid_write_leaves_nothing(minari_root) -> None:
    env = make_env("DoubleIntegrator")
    explorer = PlannerExplorer(env)
    episodes = [explorer.to_episode(e) for e in explorer.explore(200)]

    def failing():
        yield from episodes[:10]
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="filled up while the dataset was written"):
        writer_module.write_dataset(
            "full/mid-v0",
            failing(),
            env=env,
            algorithm_name="x",
            author="x",
            author_email="x@example.com",
            code_permalink="x",
            description="x",
        )
    assert not dataset_exists("full/mid-v0")
    assert not any(p.name.startswith(writer_module.STAGING_PREFIX) for p in minari_root.iterdir())


def test_estimate_is_an_upper_bound_of_the_real_size(minari_root) -> None:
    explorer = PlannerExplorer(make_env("Acrobot-cont"))
    dataset = explorer.collect(2000, "full/size-v0")
    real = dataset.storage.metadata["dataset_size"] * 1e6  # Minari reports MB
    estimate = explorer.estimated_dataset_bytes(2000, dataset.total_episodes)
    assert real <= estimate <= 3 * real
