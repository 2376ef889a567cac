"""DIR/summary.md and the plots, from the rows alone (any campaign folder can be
re-summarised: `scarab campaign SPEC --out DIR --summary-only`)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from hil_sim.campaign.results import percentile
from hil_sim.campaign.spec import CampaignSpec

# The paper's convergence times (section 4): the six-boat raft and the X.
PAPER_E_T_S = {"raft": 49.2, "x": 33.0}
WORST_SHOWN = 5
SUMMARY = "summary.md"
PLOT_E_T = "e_t.png"
PLOT_GAP = "hull_gap.png"


def _fmt(value: float | None, spec: str = ".1f") -> str:
    return "-" if value is None else format(value, spec)


def _numbers(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [float(r[key]) for r in rows if isinstance(r.get(key), (int, float)) and not isinstance(r.get(key), bool)]


def worst_first(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Failures (contact before not forming before late), then the slowest to form."""
    def badness(row):
        reason = str(row.get("reason", ""))
        rank = (0 if row.get("status") != "ok" else 1 if reason.startswith("contact")
                else 2 if not row.get("passed") else 3)
        return rank, -(row.get("e_t_s") or 1e9), row.get("min_separation_m") or 0.0
    return sorted(rows, key=badness)


def group_figures(rows: list[dict[str, Any]]) -> dict[str, Any]:
    e_t = _numbers(rows, "e_t_s")
    gaps = _numbers(rows, "min_separation_m")
    kept = [r for r in rows if "lockstep_kept" in r]
    return {
        "runs": len(rows),
        "ok": sum(r.get("status") == "ok" for r in rows),
        "failed": sum(r.get("status") == "failed" for r in rows),
        "timeout": sum(r.get("status") == "timeout" for r in rows),
        "passed": sum(bool(r.get("passed")) for r in rows),
        "e_t_median_s": percentile(e_t, 50), "e_t_p95_s": percentile(e_t, 95),
        "e_t_max_s": max(e_t) if e_t else None,
        "gap_min_m": min(gaps) if gaps else None, "gap_p5_m": percentile(gaps, 5),
        "gap_median_m": percentile(gaps, 50),
        "lockstep_broken": sum(not r["lockstep_kept"] for r in kept),
    }


def _span(values: list[float], spec: str = ".1f") -> str:
    """median / max, or '-'."""
    return "-" if not values else f"{format(percentile(values, 50), spec)} / {format(max(values), spec)}"


def spares_lines(spec: CampaignSpec, rows_by_group: dict[str, list[dict[str, Any]]]) -> list[str]:
    """The table of the groups whose runs carry the spares figures (hil_sim/metrics_spares.py):
    completed = formed, held and refilled with no contact; a false declaration is a
    live bay (or a bay before its stop) declared by some boat."""
    groups = [g for g in spec.groups if any("swap_s_max" in r for r in rows_by_group.get(g.name, []))]
    if not groups:
        return []
    lines = ["## Spares", "",
             "| group | runs | completed | completed, no false declaration | runs with a false declaration "
             "(bays declared falsely, in all) | time to declare s (median / max) | swap_s_max (median / max) "
             "| refilled_s (median / max) | smallest hull gap m | smallest gap with a live boat m |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for group in groups:
        rows = rows_by_group[group.name]
        done = [r for r in rows if r.get("passed") and r.get("refilled_s") is not None]
        false = [r for r in rows if (r.get("false_alarm_count") or 0) > 0]
        gaps = _numbers(rows, "min_separation_m")
        live_gaps = _numbers(rows, "live_min_separation_m")
        lines.append(
            f"| {group.name} | {len(rows)}/{len(group.seeds)} | {len(done)} "
            f"| {sum((r.get('false_alarm_count') or 0) == 0 for r in done)} "
            f"| {len(false)} ({sum(int(r.get('false_alarm_count') or 0) for r in rows)}) "
            f"| {_span(_numbers(rows, 'declare_s_max'))} | {_span(_numbers(rows, 'swap_s_max'))} "
            f"| {_span(_numbers(rows, 'refilled_s'))} | {_fmt(min(gaps) if gaps else None, '.3f')} "
            f"| {_fmt(min(live_gaps) if live_gaps else None, '.3f')} |")
    lines += ["", "Times from a bay's stop; the max over the run's two disabled bays "
              "('-' where some bay was never declared, or never held out by every live boat). "
              "The hull gap counts two disabled hulls drifting into each other; the live boat's gap "
              "only pairs with a boat not (yet) disabled.", ""]
    return lines


def runs_per_hour(rows: list[dict[str, Any]], sessions: list[dict[str, Any]]) -> float | None:
    wall_s = sum(s.get("wall_s", 0.0) for s in sessions)
    runs = sum(s.get("runs", 0) for s in sessions)
    return 3600.0 * runs / wall_s if wall_s > 0 and runs else None


def summary_text(spec: CampaignSpec, rows_by_group: dict[str, list[dict[str, Any]]],
                 sessions: list[dict[str, Any]], plots: list[str]) -> str:
    total = sum(len(g.seeds) for g in spec.groups)
    done = sum(len(rows) for rows in rows_by_group.values())
    all_rows = [r for rows in rows_by_group.values() for r in rows]
    rate = runs_per_hour(all_rows, sessions)
    workers = sorted({s.get("workers") for s in sessions if s.get("workers")})
    lines = [f"# Campaign {Path(spec.path).name}", "",
             f"{done} of {total} runs done; {sum(bool(r.get('passed')) for r in all_rows)} passed "
             f"(formed, held, no contact{', within the group e_t limit' if any(g.e_t_limit_s for g in spec.groups) else ''}). "
             f"Throughput: {_fmt(rate)} runs per hour"
             f"{' on ' + '/'.join(map(str, workers)) + ' worker(s)' if workers else ''}.", "",
             "| group | scenario | fidelity | runs | passed | failed | timeout | e_t median s | e_t p95 s "
             "| e_t max s | e_t limit s | smallest hull gap m (min / p5 / median) | lockstep broken |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for group in spec.groups:
        rows = rows_by_group.get(group.name, [])
        f = group_figures(rows)
        fidelity = group.fidelity or next((r.get("fidelity") for r in rows if r.get("fidelity")), "-")
        passed = f"{f['passed']} ({100.0 * f['passed'] / f['runs']:.0f} %)" if f["runs"] else "-"
        lines.append(
            f"| {group.name} | {Path(group.scenario).stem} | {fidelity} | {f['runs']}/{len(group.seeds)} "
            f"| {passed} | {f['failed']} | {f['timeout']} | {_fmt(f['e_t_median_s'])} | {_fmt(f['e_t_p95_s'])} "
            f"| {_fmt(f['e_t_max_s'])} | {_fmt(group.e_t_limit_s, 'g')} "
            f"| {_fmt(f['gap_min_m'], '.3f')} / {_fmt(f['gap_p5_m'], '.3f')} / "
            f"{_fmt(f['gap_median_m'], '.3f')} | {f['lockstep_broken']} |")
    lines += ["", f"The paper's convergence times: {PAPER_E_T_S['raft']} s (six-boat raft) and "
              f"{PAPER_E_T_S['x']} s (X), with a 1 m tolerance; these runs use the scenarios' own "
              "(0.1 m for the formations). The hull gap is the smallest distance between two hulls' "
              "circles over the run (negative: they overlapped).", ""]
    lines += spares_lines(spec, rows_by_group)
    for group in spec.groups:
        rows = rows_by_group.get(group.name, [])
        if not rows:
            continue
        lines += [f"## {group.name}: worst runs", ""]
        for row in worst_first(rows)[:WORST_SHOWN]:
            where = f" ({row['run_dir']})" if row.get("run_dir") else ""
            lines.append(f"- seed {row['seed']}: {row.get('status')}, {row.get('reason')}{where}")
        lines.append("")
    for plot in plots:
        lines += [f"![{plot}]({plot})", ""]
    return "\n".join(lines)


def write_plots(out_dir: Path, spec: CampaignSpec, rows_by_group: dict[str, list[dict[str, Any]]]) -> list[str]:
    """The e_t and hull-gap distributions per group; [] without matplotlib."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ModuleNotFoundError:
        return []
    names = [g.name for g in spec.groups if rows_by_group.get(g.name)]
    if not names:
        return []
    written = []
    for key, filename, label in (("e_t_s", PLOT_E_T, "convergence time e_t (s)"),
                                 ("min_separation_m", PLOT_GAP, "smallest hull gap over the run (m)")):
        data = [_numbers(rows_by_group[n], key) for n in names]
        if not any(data):
            continue
        fig, ax = plt.subplots(figsize=(max(4.0, 1.2 * len(names) + 2), 3.6))
        for i, values in enumerate(data):
            if values:
                ax.boxplot(values, positions=[i], widths=0.5, showfliers=False)
                ax.scatter([i] * len(values), values, s=8, alpha=0.5)
        ax.set_xticks(range(len(names)), names, rotation=20)
        ax.set_ylabel(label)
        if key == "min_separation_m":
            ax.axhline(0.0, color="red", linewidth=0.8)
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        fig.savefig(out_dir / filename, dpi=110)
        plt.close(fig)
        written.append(filename)
    return written


def write_summary(out_dir: Path, spec: CampaignSpec, rows_by_group: dict[str, list[dict[str, Any]]],
                  sessions: list[dict[str, Any]]) -> Path:
    plots = write_plots(out_dir, spec, rows_by_group)
    path = out_dir / SUMMARY
    path.write_text(summary_text(spec, rows_by_group, sessions, plots) + "\n")
    return path
