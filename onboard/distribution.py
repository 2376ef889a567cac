"""What this copy of scarab is: its version, its git commit, and the `scarab`
commands registered for it.

The commands are pyproject.toml's entry-point group `scarab.commands`. An
installed scarab reads them from its package metadata. Run from a checkout
(the folder holding `onboard/` also holds scarab's pyproject.toml), it reads the
checkout's pyproject.toml instead: a stale editable install, or a second
worktree put first on PYTHONPATH, must not see another tree's commands or
version. Other distributions may add commands to the group too.
"""
from __future__ import annotations

import functools
import subprocess
import tomllib
from importlib import metadata
from pathlib import Path

COMMAND_GROUP = "scarab.commands"
DISTRIBUTION = "scarab"


@functools.cache
def _checkout() -> tuple[Path, dict] | None:
    """(checkout folder, its pyproject's [project] table), or None."""
    root = Path(__file__).resolve().parents[1]
    try:
        with (root / "pyproject.toml").open("rb") as handle:
            project = tomllib.load(handle).get("project", {})
    except (OSError, tomllib.TOMLDecodeError):
        return None
    return (root, project) if project.get("name") == DISTRIBUTION else None


def command_entry_points() -> list[metadata.EntryPoint]:
    """Every registered command, one entry point per top-level command, sorted by
    name; a name scarab itself registers cannot be taken by another distribution."""
    checkout = _checkout()
    own: dict[str, metadata.EntryPoint] = {}
    others: list[metadata.EntryPoint] = []
    if checkout is not None:
        table = checkout[1].get("entry-points", {}).get(COMMAND_GROUP, {})
        own = {name: metadata.EntryPoint(name, value, COMMAND_GROUP) for name, value in table.items()}
    for entry in metadata.entry_points(group=COMMAND_GROUP):
        is_own = entry.dist is not None and entry.dist.name == DISTRIBUTION
        if checkout is None and is_own:
            own.setdefault(entry.name, entry)
        elif not is_own:
            others.append(entry)
    found = dict(own)
    for entry in others:
        found.setdefault(entry.name, entry)
    return [found[name] for name in sorted(found)]


def version_text() -> str:
    """`scarab 0.1.0`, and from a checkout the commit it is at (`+modified` when
    tracked files differ from it). Runs git only when asked."""
    checkout = _checkout()
    if checkout is None:
        try:
            return f"{DISTRIBUTION} {metadata.version(DISTRIBUTION)}"
        except metadata.PackageNotFoundError:
            return f"{DISTRIBUTION} (version unknown: not installed)"
    root, project = checkout
    text = f"{DISTRIBUTION} {project.get('version', '(no version)')}"
    commit = _git(root, "rev-parse", "--short=12", "HEAD")
    if commit:
        modified = _git(root, "status", "--porcelain", "--untracked-files=no")
        text += f" (commit {commit}{'+modified' if modified else ''}, checkout {root})"
    return text


def _git(root: Path, *args: str) -> str:
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""
