"""The suite's layout mirrors the packages (tests/onboard/<room>, tests/hil_sim/<room>);
the shared test harnesses live in tests/harness and the test data in tests/data.
Both the harnesses and the repository root (for tools/) are put on the import path."""
from __future__ import annotations

import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent
for path in (TESTS / "harness", TESTS.parent):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))


def pytest_addoption(parser):
    parser.addoption("--fuzz-frames", type=int, default=None,
                     help="MAVLink fuzz frames per target (default 100000, or SCARAB_FUZZ_FRAMES); "
                          "10000000 for the long run (the tests marked slow use it)")
