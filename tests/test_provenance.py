"""The machine record that datasets and the grid's run.json carry."""

import json
import sys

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


def test_piqp_build_is_the_module_piqp_loaded():
    import piqp  # noqa: F401  (loads its build)

    loaded = {
        name.removeprefix("piqp.piqp_python").lstrip("_") or "generic"
        for name in sys.modules
        if name.startswith("piqp.piqp_python")
    }
    assert loaded == {provenance.piqp_build()}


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
