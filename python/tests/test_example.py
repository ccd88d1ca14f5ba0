"""The README's Python example runs as written and finishes in under a minute."""

import subprocess
import sys
import time
from pathlib import Path

EXAMPLE = Path(__file__).parents[1] / "examples" / "q_learning_balance.py"


def test_the_example_runs_in_under_a_minute():
    started = time.monotonic()
    out = subprocess.run([sys.executable, str(EXAMPLE)], check=True, capture_output=True, text=True)
    assert time.monotonic() - started < 60
    lines = out.stdout.splitlines()
    assert lines[0].startswith("unsupervised") and lines[1].startswith("LQ-supervised")
