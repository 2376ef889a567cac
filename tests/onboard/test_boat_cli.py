"""The `scarab` command line: its registry of commands, `--version`, the extras
a command may need, and the boundary that keeps the boat's package free of the
simulator."""
from __future__ import annotations

import ast
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from onboard import cli

REPO = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def _imported_modules(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and getattr(node.func, "attr", getattr(node.func, "id", "")) in ("import_module", "__import__")):
            found.add(str(node.args[0].value))
    return found


def test_no_module_under_onboard_imports_the_simulator():
    offenders = {str(path.relative_to(REPO)): sorted(m for m in _imported_modules(path)
                                                      if m.split(".")[0] == "hil_sim")
                 for path in sorted((REPO / "onboard").rglob("*.py"))}
    assert not {path: mods for path, mods in offenders.items() if mods}


def test_help_lists_every_registered_command_and_each_has_its_own_help(capsys):
    registered = PYPROJECT["entry-points"]["scarab.commands"]
    assert {"boat", "formation", "sim", "swarm", "bench"} <= set(registered)
    parser = cli.build_parser()
    assert not capsys.readouterr().err, "a registered command failed to load"
    top_help = parser.format_help()
    for name in registered:
        assert re.search(rf"^    {name}\b", top_help, re.M), f"{name} missing from scarab --help"
    for command in parser.descendants():
        text = command.format_help()
        assert command.prog.startswith("scarab ") and "usage:" in text and command.description
    # every command's examples are in the top-level help
    assert "scarab bench tags --out" in top_help and "scarab boat --config" in top_help


def test_a_group_without_its_action_prints_its_help(capsys):
    assert cli.main(["bench"]) == 2
    out = capsys.readouterr().out
    assert "swarm" in out and "tags" in out


def test_a_bad_argument_is_one_line_from_argparse(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["bench", "swarm", "--out", "x", "--sizes", "1,six"])
    assert exit_.value.code == 2
    assert "argument --sizes: expected numbers like 1,6,9,25, got '1,six'" in capsys.readouterr().err


def test_version_gives_the_projects_version_and_in_a_checkout_its_commit():
    done = subprocess.run([sys.executable, "-m", "onboard.cli", "--version"], capture_output=True,
                          text=True, cwd=REPO, timeout=30)
    assert done.returncode == 0, done.stderr
    line = done.stdout.strip()
    assert line.startswith(f"scarab {PYPROJECT['version']}")
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short=12", "HEAD"],
                          capture_output=True, text=True)
    if head.returncode == 0:
        assert f"commit {head.stdout.strip()}" in line


def test_each_module_the_cli_blames_on_an_extra_is_in_that_extra():
    extras = PYPROJECT["optional-dependencies"]
    for module, extra in cli.EXTRA_OF_MODULE.items():
        names = {re.match(r"[A-Za-z0-9._-]+", req).group(0).lower().replace("-", "_")
                 for req in extras[extra]}
        distribution = cli.DISTRIBUTION_OF_MODULE.get(module, module).lower().replace("-", "_")
        assert distribution in names, f"{module} is not in the [{extra}] extra"
        base = {re.match(r"[A-Za-z0-9._-]+", req).group(0).lower() for req in PYPROJECT["dependencies"]}
        assert module not in base, f"{module} is a dependency of the boat's own install"


def test_missing_extra_message_names_the_command_and_the_extra():
    exc = ModuleNotFoundError("No module named 'matplotlib.pyplot'", name="matplotlib.pyplot")
    assert cli.missing_extra_message("scarab swarm", exc) == \
        "scarab swarm: needs the [sim] extra: pip install 'scarab[sim]'"
    assert cli.missing_extra_message("scarab swarm", ModuleNotFoundError("x", name="nonexistent")) is None
