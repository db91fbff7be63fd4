"""The command line alone: ``dualmm ARGS`` without running ``dualmm/__init__.py`` (as it runs once
``import dualmm`` is lazy); prints the heavy modules it imported and its CPU time [s].

    /usr/bin/time -f "%U user %S sys" python benchmarks/cli_alone.py simulate --nope
"""

from __future__ import annotations

import importlib.util
import resource
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dualmm"
HEAVY = ("numpy", "numba", "pinocchio", "matplotlib", "meshcat", "dask", "mujoco", "coal")

spec = importlib.util.spec_from_file_location(
    "dualmm", PACKAGE / "__init__.py", submodule_search_locations=[str(PACKAGE)]
)
assert spec is not None
sys.modules["dualmm"] = importlib.util.module_from_spec(spec)

from dualmm.cli import main  # noqa: E402

status = main(sys.argv[1:])
usage = resource.getrusage(resource.RUSAGE_SELF)
heavy = [name for name in HEAVY if name in sys.modules]
print(f"status {status}, heavy modules {heavy}, CPU {usage.ru_utime + usage.ru_stime:.3f} s", file=sys.stderr)
