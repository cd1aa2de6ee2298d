"""The reproduction's report: ``results.md`` and ``results.json`` with every number beside
the paper's, the sensitivity tables and the maps."""


from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

from hovercraft_sim.runs.reproduce.claims import fmt
from hovercraft_sim.sim.classify import FAILURE_KINDS

# ---------------------------------------------------------------------------------------------
# Report


def git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=Path(__file__).resolve().parent, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def _ours_text(row: dict) -> str:
    text = row["ours_text"] if row["ours_text"] is not None else fmt(
        row["ours"], row["unit"], row["ours_sd"])
    return text if row.get("valid", True) else f"({text})"


def _paper_text(row: dict) -> str:
    if row["paper_text"] is not None:
        return row["paper_text"]
    return fmt(row["paper"], row["unit"], row["paper_sd"])


def _verdict(v: bool | None, flown: bool = True) -> str:
    if not flown:
        return "not flown"
    return {True: "yes", False: "**NO**", None: "info"}[v]


def write_report(out: Path, report: dict[str, Any]) -> tuple[Path, Path]:
    """Write results.json and results.md."""
    js = out / "results.json"
    js.write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    lines = [
        "# Reproduction of Serres & Ruffier (2015), section 4",
        "",
        f"`hovercraft reproduce{' --quick' if report['quick'] else ''}`, commit "
        f"{report['commit'] or 'unknown'}, {report['date']}, {report['n_flights']} flights in "
        f"{report['elapsed_s']:.0f} s on {report['workers']} workers.",
        "Wall time by phase: " + ", ".join(
            f"{k.removesuffix('_s').replace('section4', 'section 4')} {v:.0f} s"
            for k, v in report["timing"].items()) + ".",
        "Surge/sway friction zeta = " + f"{report['zeta']:g} kg/s"
        + (f" (parameter file {report['params_file']})" if report["params_file"] else
           " (default)") + ".",
    ]
    if report["quick"]:
        lines += ["", "**Quick run**: reduced start sets (the single-run poses and the last "
                  "pose of each set, 4 S-turn flights), small robustness maps. The numbers "
                  "are not the reproduction's; run without --quick for those."]
    lines += [
        "",
        f"{report['summary']['within']} of {report['summary']['judged']} judged numbers are "
        "within their tolerance. Tolerances and why they are that wide, and the likely "
        "causes of every difference: docs/reproduction.md.",
        "",
        "## The numbers of section 4",
        "",
        "| claim | source | paper | ours | ours - paper | tolerance | within | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in report["rows"]:
        diff = row["difference"]
        dtext = "" if diff is None else fmt(diff, row["unit"])
        if row["relative_difference"] is not None:
            dtext += f" ({100 * row['relative_difference']:+.0f} %)"
        unit = f" {row['unit']}" if row["unit"] not in ("", "count") else ""
        ounit = unit if row["ours_text"] is None and row["ours"] is not None else ""
        lines.append(f"| {row['quantity']} | {row['source']} | {_paper_text(row)}{unit} | "
                     f"{_ours_text(row)}{ounit} | {dtext} | "
                     f"{row['tolerance_text']} | {_verdict(row['within'], row['flown'])} | "
                     f"{row['note']} |")
    lines += ["", "## Flights", "",
              "| experiment | world | flights | exited | collided | other | failure kinds |"
              " seeds |", "|---|---|---|---|---|---|---|---|"]
    for key, e in report["experiments"].items():
        fl = e["flights"]
        ok = sum(f["outcome"] == "exited" for f in fl)
        col = sum(f["outcome"] == "collided" for f in fl)
        kinds: dict[str, int] = {}
        for f in fl:
            if f["kind"] != "exited":
                kinds[f["kind"]] = kinds.get(f["kind"], 0) + 1
        seeds = e["seeds"]
        stext = f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) \
            else ", ".join(map(str, seeds))
        lines.append(f"| {key} | {e['world']} | {len(fl)} | {ok} | {col} | "
                     f"{len(fl) - ok - col} | "
                     + (", ".join(f"{n} {k}" for k, n in sorted(kinds.items())) or "-")
                     + f" | {stext} |")
    lines += ["", "The steady-state flight (`steady`) ends at its 50 s time limit by design "
              "(`timed_out`): its corridor is longer than what it covers."]
    literal = report["sensitivity"].get("paper_literal")
    robust = report["sensitivity"].get("robust")
    if literal:
        nominal = {r["key"]: r for r in report["rows"]}
        judged = [k for k, r in nominal.items() if r["rule"] != "info"]
        n_def = sum(bool(nominal[k]["within"]) for k in judged)
        n_lit = sum(bool(literal["rows"][k]["within"]) for k in judged)
        lines += ["", "## The letter of the paper beside our readings", "",
                  f"The same flights with `config/paper_literal.yaml` ({literal['description']}): "
                  f"{n_lit} of {len(judged)} judged numbers within tolerance, against {n_def} "
                  "with the defaults. docs/model.md (\"Readings\") says which sentence each "
                  "default reads and what removing it costs."]
        header = "| claim | paper | defaults | within | paper_literal | within |"
        rule = "|---|---|---|---|---|---|"
        if robust:
            n_rob = sum(bool(robust["rows"][k]["within"]) for k in judged)
            lines += ["", f"The robust autopilot ({robust['description']}): {n_rob} of "
                      f"{len(judged)} within tolerance; "
                      "it is not a reading of the paper, and its numbers are no claim about "
                      "the paper's."]
            header += " robust (beyond the paper) | within |"
            rule += "---|---|"
        lines += ["", header, rule]
        for k in judged:
            n = nominal[k]
            r = {**n, **literal["rows"][k]}
            row = (f"| {n['quantity']} | {_paper_text(n)} | {_ours_text(n)} | "
                   f"{_verdict(n['within'])} | {_ours_text(r)} | {_verdict(r['within'])} |")
            if robust:
                b = {**n, **robust["rows"][k]}
                row += f" {_ours_text(b)} | {_verdict(b['within'])} |"
            lines.append(row)
    if report["sensitivity"]:
        lines += ["", "## Sensitivity to what the paper does not give", "",
                  "Each variant re-flies the experiments it touches (the friction: all of them; "
                  "a world's geometry: that world's), same seeds. Only the numbers that "
                  "moved are listed.", "",
                  "| variant | claim | nominal | variant | change | within |",
                  "|---|---|---|---|---|---|"]
        nominal = {r["key"]: r for r in report["rows"]}
        for vkey, v in report["sensitivity"].items():
            moved = 0
            for key, r in v["rows"].items():
                n = nominal[key]
                same = (r["ours"] == n["ours"] and r["ours_text"] == n["ours_text"])
                if same:
                    continue
                moved += 1
                ch = "" if r["ours"] is None or n["ours"] is None or n["rule"] == "true" \
                    else fmt(r["ours"] - n["ours"], n["unit"])
                lines.append(f"| {vkey} | {n['quantity']} | {_ours_text(n)} | "
                             f"{_ours_text({**n, **r})} | {ch} | {_verdict(r['within'])} |")
            if not moved:
                lines.append(f"| {vkey} | (no number moved) | | | | |")
        lines += ["", "Variants:", ""]
        lines += [f"* `{k}`: {v['description']}" for k, v in report["sensitivity"].items()]
    if report["robustness"]:
        lines += ["", "## Robustness maps", "",
                  "Start positions across the entrance x start headings (corridor axis +- 60 "
                  "deg), several noise seeds; `robustness_<world>.png` / `.json`.", "",
                  "| world | flights | success | " + " | ".join(
                      k for k in FAILURE_KINDS if k != "exited") + " |",
                  "|---|---|---|" + "---|" * (len(FAILURE_KINDS) - 1)]
        for w, r in report["robustness"].items():
            t = r["totals"]
            lines.append(f"| {w} | {r['n_runs']} | {100 * r['success_rate']:.1f} % | "
                         + " | ".join(str(t[k]) for k in FAILURE_KINDS if k != "exited")
                         + " |")
        lines += ["", "Failure kinds:", ""]
        lines += [f"* `{k}`: {v}" for k, v in FAILURE_KINDS.items()]
    lines += ["", "## Figures", ""]
    lines += [f"* [{p}]({p})" for p in report["figures"]]
    md = out / "results.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return js, md


