"""The machine record that datasets and the grid's run.json carry."""

import json
import os
import subprocess
import sys
from pathlib import Path

from pps_explore import provenance


def test_cpu_info_reads_the_model_and_the_vector_flags(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(
        "processor\t: 0\nmodel name\t: AMD EPYC\n"
        "flags\t\t: fpu sse2 ssse3 fma sse4_1 sse4_2 avx avx2 avx512f avx512bw bmi2\n\n"
        "processor\t: 1\nmodel name\t: AMD EPYC\nflags\t\t: fpu\n"
    )
    assert provenance.cpu_info(cpuinfo) == {
        "cpu_model": "AMD EPYC",
        "cpu_vector_flags": ["avx", "avx2", "avx512bw", "avx512f", "fma", "sse4_1", "sse4_2"],
    }
    assert provenance.cpu_info(tmp_path / "missing") == {}


def test_piqp_module_names_each_build():
    assert provenance.piqp_module("generic") == "piqp.piqp_python"
    assert provenance.piqp_module("avx2") == "piqp.piqp_python_avx2"
    assert provenance.piqp_module("avx512") == "piqp.piqp_python_avx512"


def test_piqp_build_is_the_module_piqp_loaded():
    import piqp  # noqa: F401  (loads its build)

    loaded = {name for name in sys.modules if name.startswith("piqp.piqp_python")}
    assert loaded == {provenance.piqp_module(provenance.piqp_build())}


def test_package_versions_say_what_is_missing():
    found = provenance.package_versions(("numpy", "no-such-package-pps"))
    assert found["numpy"] == __import__("numpy").__version__
    assert found["no-such-package-pps"] == "not installed"


def test_machine_info_is_json_and_records_xla_flags(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_max_isa=SSE4_2")
    info = provenance.machine_info()
    assert json.loads(json.dumps(info)) == info
    assert info["xla_flags"] == "--xla_cpu_max_isa=SSE4_2"
    assert set(info["packages"]) == set(provenance.NUMERICAL_PACKAGES)
    assert "not installed" not in info["packages"].values()
    monkeypatch.delenv("XLA_FLAGS")
    assert provenance.machine_info()["xla_flags"] == ""


def test_host_info_is_the_cpu_part_of_machine_info():
    """What a run's wall time depends on: the CPU fields, not the package versions."""
    host, machine = provenance.host_info(), provenance.machine_info()
    assert json.loads(json.dumps(host)) == host
    assert host == {k: machine[k] for k in ("cpu_model", "cpu_vector_flags", "cpu_count")}
    assert host["cpu_count"] == os.cpu_count() and "packages" not in host


def _git(repo, *args):
    env = {
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@t.invalid",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@t.invalid",
        "PATH": os.environ["PATH"],
        "HOME": str(repo),
    }
    return subprocess.run(
        ["git", "-C", str(repo), *args], check=True, capture_output=True, text=True, env=env
    ).stdout.strip()


def test_source_info_names_the_commit_and_what_differs_from_it(tmp_path, monkeypatch):
    repo = tmp_path / "checkout"
    for path in ("pps_explore/a.py", "baselines/b.py", "baselines/results/r.csv", "notes.txt"):
        (repo / path).parent.mkdir(parents=True, exist_ok=True)
        (repo / path).write_text("x = 1\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "HEAD")
    assert provenance.source_info(repo) == {"commit": head, "modified": []}

    (repo / "baselines/results/r.csv").write_text("a result, not code\n")
    (repo / "notes.txt").write_text("not under SOURCE_PATHS\n")
    assert provenance.source_info(repo)["modified"] == []
    (repo / "pps_explore/a.py").write_text("x = 2\n")  # changed, not staged
    (repo / "baselines/new.py").write_text("")  # new, not tracked
    _git(repo, "mv", "baselines/b.py", "baselines/c.py")  # staged rename
    assert provenance.source_info(repo) == {
        "commit": head,
        "modified": ["baselines/c.py", "baselines/new.py", "pps_explore/a.py"],
    }

    unknown = {"commit": None, "modified": None}
    assert provenance.source_info(tmp_path / "not-a-checkout") == unknown
    assert provenance.source_info(repo / "pps_explore") == unknown  # inside another repo
    monkeypatch.setenv("PATH", str(tmp_path / "no-git-here"))
    assert provenance.source_info(repo) == unknown


def test_source_info_of_the_running_code_is_this_checkout():
    info = provenance.source_info()
    root = Path(provenance.__file__).resolve().parents[1]
    if not (root / ".git").exists():
        assert info == {"commit": None, "modified": None}  # installed, not a checkout
        return
    assert info["commit"] == _git(root, "rev-parse", "HEAD") and len(info["commit"]) == 40
    assert isinstance(info["modified"], list)
