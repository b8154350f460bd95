# SPDX-License-Identifier: GPL-2.0-or-later
"""The one-command setup and the CI contract: Debian's interpreter, quiet idempotent setup,
and a test command that fails on a failing test and on "no tests"."""
import os
import re
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _make(*args, **kwargs):
    return subprocess.run(["make", "-s", "-C", ROOT, *args], capture_output=True, text=True,
                          timeout=600, **kwargs)


def test_makefile_names_debian_python():
    text = open(os.path.join(ROOT, "Makefile")).read()
    assert re.search(r"^PYTHON\s*:=\s*/usr/bin/python3\s*$", text, re.M)
    # no recipe calls a bare python3 that could resolve to another interpreter on PATH
    recipes = [line for line in text.splitlines() if line.startswith("\t")]
    assert not [r for r in recipes if re.search(r"(^|\s)python3?\s", r)]


def test_setup_is_quiet_when_everything_is_installed():
    result = _make("setup")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "" and result.stderr.strip() == ""


def test_test_command_fails_on_failure_and_on_no_tests(tmp_path):
    failing = tmp_path / "test_fails.py"
    failing.write_text("def test_fails():\n    assert 1 == 2\n")
    env = dict(os.environ, PYTEST_ADDOPTS="-p no:cacheprovider")
    result = _make("test", f"PYTEST_ARGS={failing} --rootdir={tmp_path}", env=env)
    assert result.returncode != 0 and "1 failed" in result.stdout
    result = _make("test", "PYTEST_ARGS=-k no_test_has_this_name tests/test_params.py", env=env)
    assert result.returncode != 0 and "Error 5" in result.stderr     # pytest: no tests collected
    assert "deselected" in result.stdout or "no tests ran" in result.stdout   # (with pytest-xdist)


def test_ci_runs_the_readme_test_command():
    ci = open(os.path.join(ROOT, ".ci", "run")).read()
    readme = open(os.path.join(ROOT, "README.md")).read()
    assert "make test" in readme and re.search(r"^make test\s*$", ci, re.M)


def test_make_test_builds_a_module_fixture_once_and_spreads_the_other_tests(tmp_path):
    """make test's scheduling (tests/conftest.py, --dist loadgroup): the tests sharing a module
    fixture run on one worker, which builds it once; the others are shared out one by one."""
    (tmp_path / "conftest.py").write_text(open(os.path.join(ROOT, "tests", "conftest.py")).read())
    log = tmp_path / "log"
    (tmp_path / "test_scheduling.py").write_text(f"""
import os, time
import pytest

def _log(what):
    with open({str(log)!r}, "a") as f:
        f.write(what + " " + os.environ.get("PYTEST_XDIST_WORKER", "none") + "\\n")

@pytest.fixture(scope="module")
def shared():
    _log("fixture")

@pytest.mark.parametrize("i", range(6))
def test_uses_the_fixture(shared, i):
    pass

@pytest.mark.parametrize("i", range(6))
def test_on_its_own(i):
    time.sleep(0.3)
    _log("alone")
""")
    env = dict(os.environ, PYTEST_ADDOPTS="-p no:cacheprovider")
    result = _make("test", "TEST_WORKERS=2", f"PYTEST_ARGS={tmp_path} --rootdir={tmp_path}", env=env)
    assert result.returncode == 0 and "12 passed" in result.stdout, result.stdout + result.stderr
    lines = log.read_text().split("\n")
    assert sum(line.startswith("fixture") for line in lines) == 1
    assert len({line.split()[1] for line in lines if line.startswith("alone")}) == 2
