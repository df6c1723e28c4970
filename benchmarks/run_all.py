"""Run every benchmark in this folder (each a bench_*.py with a main()), then their ratios.

A benchmark's ``main()`` prints its tables; if it returns a dict of headline figures (speed
ratios, deviations), they are repeated in the summary at the end, all from this one run.
"""

import importlib.util
import sys
import time
from pathlib import Path

here = Path(__file__).resolve().parent
sys.path.insert(0, str(here))
summary = []
for path in sorted(here.glob("bench_*.py")):
    print(f"\n=== {path.stem} ===", flush=True)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    t0 = time.perf_counter()
    spec.loader.exec_module(module)
    out = module.main()
    summary.append((path.stem, time.perf_counter() - t0, out))

print("\n=== summary (this run) ===")
for name, seconds, out in summary:
    figures = (
        ", ".join(f"{k} {v:.3g}" for k, v in out.items())
        if isinstance(out, dict)
        else "ratios in its table above"
    )
    print(f"{name:22s} {seconds:7.1f} s   {figures}")
