"""Every formation scenario forms and holds over many seeds, on the full
simulator: the campaign tests/data/campaigns/formation-seeds.yaml (slow:
`pytest -m slow tests/hil_sim/test_swarm_seeds.py`; about an hour on two cores).

Each run is a real `scarab swarm` (simulator + one boat process per boat,
MAVLink over UDP, neighbour records over TCP) on a LocalCluster; a run passes
when it formed within its group's e_t limit, held e_f < 0.1 m for the
scenario's 20 s, and no two hulls touched. The campaign folder (runs.csv,
summary.md, the failures' run folders) is $SCARAB_SEED_TABLE_DIR, else pytest's
temporary directory; the same sweep outside pytest:

    scarab campaign tests/data/campaigns/formation-seeds.yaml --out runs/seeds
"""
from __future__ import annotations

import os
from pathlib import Path

import pytest

SPEC = Path(__file__).resolve().parents[1] / "data" / "campaigns" / "formation-seeds.yaml"


@pytest.mark.slow
@pytest.mark.timeout(4 * 3600)
def test_every_seed_forms_and_holds_without_contact(tmp_path):
    pytest.importorskip("distributed", reason="needs the [campaign] extra")
    from hil_sim.campaign.command import run_campaign
    from hil_sim.campaign.results import read_runs_csv
    from hil_sim.campaign.spec import load_campaign

    out = Path(os.environ.get("SCARAB_SEED_TABLE_DIR", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    run_campaign(load_campaign(SPEC), out, port_base=22550)
    rows = read_runs_csv(out / "runs.csv")
    print((out / "summary.md").read_text())
    failed = [f"{r['group']} seed {r['seed']}: {r['reason']}" for r in rows if r["passed"] != "True"]
    assert len(rows) == sum(len(g.seeds) for g in load_campaign(SPEC).groups)
    assert not failed, "\n".join(failed)
