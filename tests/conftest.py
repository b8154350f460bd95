# SPDX-License-Identifier: GPL-2.0-or-later
"""How make test shares the tests out over pytest-xdist's workers (--dist loadgroup, Makefile):
the tests that use one of their file's module-scoped fixtures form one group per file and
fixtures, which one worker runs, so that the fixture is built once; every other test is shared
out on its own, so that one file's long runs spread over the workers (with --dist loadfile,
tests/test_rate_law.py's 390 s ran on one worker).

Each worker, and every engine it starts, uses one thread of BLAS, OpenMP and numba, as the study's
jobs do (verification/runner.py): two workers whose OpenBLAS threads compete for two cores spin
(tests/test_continuum.py's elastic solve of Winkler's panel: 695 s with 2 threads a worker beside
two other processes, 22 s with 1)."""
import os

import pytest
from threadpoolctl import threadpool_limits

from verification.runner import one_core_env

os.environ.update(one_core_env())           # the engines' subprocesses
threadpool_limits(limits=1)                 # this process: numpy may be loaded already


@pytest.hookimpl(tryfirst=True)         # before xdist's, which reads the groups
def pytest_collection_modifyitems(config, items):
    for item in items:
        shared = sorted(name for name, defs in item._fixtureinfo.name2fixturedefs.items()
                        if defs[-1].scope == "module"
                        and getattr(defs[-1].func, "__module__", None) == item.module.__name__)
        if shared:
            item.add_marker(pytest.mark.xdist_group(f"{item.module.__name__}:{'+'.join(shared)}"))
