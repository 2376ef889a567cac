"""The campaign file: YAML with `groups:`, each a set of seeded runs of one scenario.

    groups:
      - name: raft              # unique; names the run folders and the summary's rows
        scenario: raft-2x3      # a packaged name, or a path (relative to this file)
        seeds: 1-200            # a range, or a list: [1, 5, 9]
        fidelity: sensor        # sensor | camera (default: the scenario's own)
        overrides:              # merged over the scenario file (any of its keys)
          environment: {wind_speed_mps: 8.0}
        time_limit_s: 900       # wall seconds one run may take before it is killed
        e_t_limit_s: 120        # a run passes only if it formed by then (optional)
    keep_run_folders: failures  # failures (default) | all

Loading checks every field and names the file and the key of the first bad one
(CampaignSpecError); nothing runs from a half-read campaign.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from onboard.config_reader import read_yaml_document

DEFAULT_TIME_LIMIT_S = 1800.0
FIDELITIES = ("sensor", "camera")
KEEP_CHOICES = ("failures", "all")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


class CampaignSpecError(ValueError):
    """A campaign file that cannot be run; the message names the file and key."""


@dataclass(frozen=True)
class Group:
    name: str
    scenario: str                 # as a scenario loader takes it: a name or a resolved path
    seeds: tuple[int, ...]
    fidelity: str | None
    overrides: dict[str, Any] = field(default_factory=dict)
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    e_t_limit_s: float | None = None


@dataclass(frozen=True)
class RunTask:
    """One run: everything a worker needs, and nothing that ties it to a host
    but the campaign folder (which must be reachable from every worker)."""
    group: str
    scenario: str
    seed: int
    fidelity: str | None
    overrides: dict[str, Any]
    time_limit_s: float
    e_t_limit_s: float | None
    run_dir: str
    keep_run_folder: bool
    # where relative paths inside the scenario (a shape file) are meant from:
    # the folder the campaign was started in
    workdir: str

    @property
    def run_id(self) -> str:
        return run_id(self.group, self.seed)


@dataclass(frozen=True)
class CampaignSpec:
    path: str
    groups: tuple[Group, ...]
    keep_run_folders: str = "failures"

    def tasks(self, out_dir: Path, workdir: str | None = None) -> list[RunTask]:
        """Every run of the campaign, group by group, seeds in the order given."""
        workdir = workdir or os.getcwd()
        return [RunTask(group=g.name, scenario=g.scenario, seed=seed, fidelity=g.fidelity,
                        overrides=g.overrides, time_limit_s=g.time_limit_s, e_t_limit_s=g.e_t_limit_s,
                        run_dir=str(out_dir / "runs" / g.name / f"seed-{seed}"),
                        keep_run_folder=self.keep_run_folders == "all", workdir=workdir)
                for g in self.groups for seed in g.seeds]


def run_id(group: str, seed: int) -> str:
    return f"{group}/seed-{seed}"


def parse_seeds(value: Any) -> tuple[int, ...]:
    """`1-200`, `7`, or a list of integers -> the seeds, in order, no repeats."""
    if isinstance(value, bool):
        raise ValueError(f"expected a range like 1-200 or a list of seeds, got {value!r}")
    if isinstance(value, int):
        seeds = [value]
    elif isinstance(value, str):
        match = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", value)
        if not match:
            raise ValueError(f"expected a range like 1-200 or a list of seeds, got {value!r}")
        first, last = int(match.group(1)), int(match.group(2) or match.group(1))
        if last < first:
            raise ValueError(f"range {value!r} ends before it starts")
        seeds = list(range(first, last + 1))
    elif isinstance(value, list) and value:
        if not all(isinstance(s, int) and not isinstance(s, bool) for s in value):
            raise ValueError(f"expected a list of integer seeds, got {value!r}")
        seeds = list(value)
    else:
        raise ValueError(f"expected a range like 1-200 or a list of seeds, got {value!r}")
    if any(s < 0 for s in seeds):
        raise ValueError(f"seeds must be >= 0, got {value!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"a seed is listed twice in {value!r}")
    return tuple(seeds)


def _resolve_scenario(text: str, spec_dir: Path) -> str:
    """A path (it names a .yaml, or exists next to the campaign file) is made
    absolute against the campaign file's folder; a bare name stays a name."""
    candidate = Path(text).expanduser()
    if candidate.suffix in (".yaml", ".yml") or (spec_dir / candidate).exists():
        return str(candidate if candidate.is_absolute() else (spec_dir / candidate).resolve())
    return text


_GROUP_KEYS = ("name", "scenario", "seeds", "fidelity", "overrides", "time_limit_s", "e_t_limit_s")


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
        raise CampaignSpecError(f"{where}: expected a number > 0, got {value!r}")
    return float(value)


def _group(raw: Any, where: str, spec_dir: Path) -> Group:
    if not isinstance(raw, dict):
        raise CampaignSpecError(f"{where}: expected a mapping with name, scenario and seeds, got {raw!r}")
    unknown = sorted(set(raw) - set(_GROUP_KEYS))
    if unknown:
        raise CampaignSpecError(f"{where}.{unknown[0]}: unknown key (typo?); known keys: {', '.join(_GROUP_KEYS)}")
    for key in ("name", "scenario", "seeds"):
        if key not in raw:
            raise CampaignSpecError(f"{where}.{key}: missing (required)")
    name = raw["name"]
    if not isinstance(name, str) or not _NAME.match(name):
        raise CampaignSpecError(f"{where}.name: expected a name of letters, digits, '.', '_' or '-', got {name!r}")
    scenario = raw["scenario"]
    if not isinstance(scenario, str) or not scenario:
        raise CampaignSpecError(f"{where}.scenario: expected a scenario name or path, got {scenario!r}")
    try:
        seeds = parse_seeds(raw["seeds"])
    except ValueError as exc:
        raise CampaignSpecError(f"{where}.seeds: {exc}") from None
    fidelity = raw.get("fidelity")
    if fidelity is not None and fidelity not in FIDELITIES:
        raise CampaignSpecError(f"{where}.fidelity: expected one of {', '.join(FIDELITIES)}, got {fidelity!r}")
    overrides = raw.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise CampaignSpecError(f"{where}.overrides: expected a mapping of scenario keys, got {overrides!r}")
    time_limit = _number(f"{where}.time_limit_s", raw.get("time_limit_s", DEFAULT_TIME_LIMIT_S))
    e_t_limit = raw.get("e_t_limit_s")
    return Group(name=name, scenario=_resolve_scenario(scenario, spec_dir), seeds=seeds, fidelity=fidelity,
                 overrides=overrides, time_limit_s=time_limit,
                 e_t_limit_s=None if e_t_limit is None else _number(f"{where}.e_t_limit_s", e_t_limit))


def load_campaign(path: str | Path) -> CampaignSpec:
    path = Path(path)
    data = read_yaml_document(path, "campaign YAML file", CampaignSpecError)
    if not isinstance(data, dict):
        raise CampaignSpecError(f"{path}: expected a mapping with groups:, got {type(data).__name__}")
    unknown = sorted(set(data) - {"groups", "keep_run_folders"})
    if unknown:
        raise CampaignSpecError(f"{path}: {unknown[0]}: unknown key (typo?); known keys: groups, keep_run_folders")
    raw_groups = data.get("groups")
    if not isinstance(raw_groups, list) or not raw_groups:
        raise CampaignSpecError(f"{path}: groups: expected a non-empty list of run groups")
    try:
        groups = tuple(_group(raw, f"groups[{i}]", path.parent) for i, raw in enumerate(raw_groups))
    except CampaignSpecError as exc:
        raise CampaignSpecError(f"{path}: {exc}") from None
    names = [g.name for g in groups]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise CampaignSpecError(f"{path}: groups: the name {twice!r} is used twice")
    keep = data.get("keep_run_folders", "failures")
    if keep not in KEEP_CHOICES:
        raise CampaignSpecError(f"{path}: keep_run_folders: expected one of {', '.join(KEEP_CHOICES)}, got {keep!r}")
    return CampaignSpec(path=str(path), groups=groups, keep_run_folders=keep)
