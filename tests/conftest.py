"""Test configuration: the tests' own modules importable, and hypothesis in CI.

In CI (``CI`` set) hypothesis runs derandomised: the same examples every run, so
a submission is judged on reproducible cases. Locally it explores new ones.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import settings

sys.path.insert(0, str(Path(__file__).parent))

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
