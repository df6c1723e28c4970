"""Run every benchmark in this folder (each a bench_*.py with a main()), then their ratios.

A benchmark's ``main()`` prints its tables; if it returns a dict of headline figures (speed
ratios, deviations), they are repeated in the summary at the end, all from this one run. A
benchmark that fails is reported in the summary (the others still run) and makes the exit
status non-zero.
"""

import importlib.util
import sys
import time
import traceback
from pathlib import Path

here = Path(__file__).resolve().parent
sys.path.insert(0, str(here))
summary = []
failed = False
for path in sorted(here.glob("bench_*.py")):
    print(f"\n=== {path.stem} ===", flush=True)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    t0 = time.perf_counter()
    try:
        spec.loader.exec_module(module)
        out = module.main()
    except Exception as exc:  # report it and go on with the other benchmarks
        traceback.print_exc()
        out, failed = f"FAILED: {type(exc).__name__}: {exc}", True
    summary.append((path.stem, time.perf_counter() - t0, out))

print("\n=== summary (this run) ===")
for name, seconds, out in summary:
    if isinstance(out, dict):
        figures = ", ".join(f"{k} {v:.3g}" for k, v in out.items())
    elif isinstance(out, str):
        figures = out
    else:
        figures = "ratios in its table above"
    print(f"{name:22s} {seconds:7.1f} s   {figures}")
sys.exit(1 if failed else 0)
