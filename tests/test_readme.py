"""The README's library example runs and does what it says."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example_runs_and_meets_its_overshoot():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "README has no python example"
    out = io.StringIO()
    namespace: dict = {}
    with contextlib.redirect_stdout(out):
        exec(compile(blocks[0], "README.md", "exec"), namespace)
    assert abs(namespace["d"] - 0.1494) < 1e-3
    assert "overshoot=0.0499999" in out.getvalue() or "overshoot=0.05" in out.getvalue()
    for block in blocks[1:]:  # the later examples run in the first one's namespace
        with contextlib.redirect_stdout(out):
            exec(compile(block, "README.md", "exec"), namespace)
    assert "mode='normal'" in out.getvalue()
