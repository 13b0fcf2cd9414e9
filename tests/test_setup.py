"""What a fresh machine's ``make test`` installs covers what the tests ask for.

The development machine keeps every package earlier sessions installed, so a test
that needs a system package ``make test`` never installs passes here and fails on a
fresh clone. These checks read the names, not the machine: every ``need("NAME")`` in
the tests must be a requirement of scripts/setup.sh and in the Makefile's TEST_NEEDS.
"""

from __future__ import annotations

import ast
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SETUP = ROOT / "scripts" / "setup.sh"


def make_variable(name: str) -> list[str]:
    out = subprocess.run(["make", "-s", "-C", str(ROOT), "--no-print-directory",
                          f"--eval=print-var: ; @echo $({name})", "print-var"],
                         capture_output=True, text=True, check=True).stdout
    return out.split()


def asked_for() -> dict[str, list[str]]:
    """Each requirement a test asks for with need(...), and where; a non-literal argument is an error."""
    asked: dict[str, list[str]] = {}
    for path in sorted((ROOT / "tests").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "need":
                arg = node.args[0] if node.args else None
                where = f"{path.relative_to(ROOT)}:{node.lineno}"
                assert isinstance(arg, ast.Constant) and isinstance(arg.value, str), \
                    f"{where}: need() takes a requirement's name, as scripts/setup.sh spells it"
                asked.setdefault(arg.value, []).append(where)
    return asked


def test_every_requirement_a_test_asks_for_is_one_make_test_installs():
    known = set(subprocess.run(["bash", str(SETUP), "--names"], capture_output=True, text=True,
                               check=True).stdout.split())
    installed_by_make_test = set(make_variable("TEST_NEEDS"))
    asked = asked_for()
    assert asked, "the scan found no need(...) at all: it is broken"
    for name, where in asked.items():
        assert name in known, f"{where}: {name!r} is not a requirement of scripts/setup.sh"
        assert name in installed_by_make_test, \
            f"{where}: the tests need {name!r}, which `make test` never installs (Makefile TEST_NEEDS)"
    assert installed_by_make_test <= known


def test_serving_installs_a_subset_of_what_testing_does():
    assert set(make_variable("SERVE_NEEDS")) <= set(make_variable("TEST_NEEDS"))


@pytest.mark.parametrize("args, code", [(["--check", "no-such-thing"], 2), (["no-such-thing"], 2)])
def test_setup_refuses_an_unknown_name(args, code):
    run = subprocess.run(["bash", str(SETUP), *args], capture_output=True, text=True)
    assert run.returncode == code and "unknown requirement 'no-such-thing'" in run.stderr
