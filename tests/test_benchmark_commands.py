"""Every benchmark command imports: a merge that moves a helper must not break one unnoticed
(``benchmarks/faults.py`` and ``soak.py`` once failed at their first import, and nothing ran
them).  In process, without running them (each has a ``__main__`` guard)."""
import importlib.util
import pathlib
import sys

import pytest

BENCHMARKS = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize("path", sorted(BENCHMARKS.glob("*.py")), ids=lambda p: p.name)
def test_a_benchmark_command_imports(path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))        # as ``python benchmarks/X.py`` has it
    spec = importlib.util.spec_from_file_location(f"benchmark_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # as an imported module (dataclasses)
    spec.loader.exec_module(module)
    assert path.stem == "figures" or callable(module.main)
