"""Check a demo output directory: files present, results.json keys, report tables, and the
targets of the demo issue (OPT/FRIC at most 5 % of NO PS mean tracking and 8 % of mean
geometric error, the paper's ordering of the DDA cases, AdeptOne learned PD at most 5 % of
NO PS max tracking); and the smooth (torque-rate-limited) plans' rows: present, every limit
held at 10 kHz to 1e-6, the DDA's plan at most 3 % longer than bang-bang (issue 13) and its
OPT/FRIC at most 5 % of that plan's NO PS mean tracking; and the rows beyond the paper
(the DDA's drive, the streamed AdeptOne's interface delay in the inverse): present, no
worse than without them, the streamed AdeptOne within 20 % of no preshaping."""

import json
import sys
from pathlib import Path

CASES = ["dda_no_ps", "dda_ps", "dda_opt", "dda_ps_fric", "dda_opt_fric", "adept_no_ps", "adept_opt"]
ORDER = ["dda_no_ps", "dda_ps", "dda_opt", "dda_ps_fric", "dda_opt_fric"]
KEYS = ["mean_tracking_mm", "max_tracking_mm", "mean_geometric_mm", "max_geometric_mm", "trials"]
SMOOTH_CASES = ["dda_smooth_no_ps", "dda_smooth_opt_fric", "adept_smooth_no_ps", "adept_smooth_opt",
                "adept_stiff_smooth_no_ps", "adept_stiff_smooth_opt"]
#: beyond the paper: the DDA's drive (delay, current lag) and the streamed AdeptOne's
#: interface delay (the reference sent early) in the inverse
BEYOND_CASES = ["dda_opt_fric_delay", "dda_opt_fric_drive", "dda_smooth_opt_fric_drive",
                "adept_stiff_opt_sent", "adept_stiff_smooth_opt_sent"]
SMOOTH_KEYS = ["torque_rate_nm_s", "duration_s", "bang_bang_duration_s", "duration_ratio",
               "rate_violation_10khz", "limit_violation_10khz"]


def main(out: str) -> int:
    d = Path(out)
    problems = []
    res = json.loads((d / "results.json").read_text())
    for c in CASES + SMOOTH_CASES + BEYOND_CASES:
        if c not in res.get("cases", {}):
            problems.append(f"results.json: missing case {c}")
            continue
        for k in KEYS:
            v = res["cases"][c].get(k)
            if not isinstance(v, (int, float)):
                problems.append(f"results.json: cases.{c}.{k} missing or not a number: {v!r}")
    for robot in ("dda", "adept"):
        for k in SMOOTH_KEYS:
            if k not in res.get("smooth", {}).get(robot, {}):
                problems.append(f"results.json: smooth.{robot}.{k} missing")
    if not problems:
        problems += targets(res["cases"])
        problems += smooth_targets(res["cases"], res["smooth"])
    report = (d / "report.md").read_text()
    for word in ("NO PS", "OPT/FRIC", "AdeptOne", "paper", "Smooth plans"):
        if word not in report:
            problems.append(f"report.md: no {word!r}")
    pngs = sorted(p.name for p in d.glob("*.png"))
    if len(pngs) < 5:
        problems.append(f"expected at least 5 figures, got {pngs}")
    for p in problems:
        print("check_demo:", p)
    print(f"check_demo: {len(CASES) + len(SMOOTH_CASES) + len(BEYOND_CASES)} cases, {len(pngs)} figures, "
          f"{len(problems)} problems")
    return 1 if problems else 0


def targets(cases: dict) -> list[str]:
    """The issue's targets; prints each ratio, returns the misses."""
    out = []

    def ratio(case, base, key, limit):
        r = cases[case][key] / cases[base][key]
        print(f"check_demo: {case}/{base} {key} = {100 * r:.2f} % (target <= {100 * limit:.0f} %)")
        if not r <= limit:
            out.append(f"target missed: {case} {key} is {100 * r:.2f} % of {base}")

    ratio("dda_opt_fric", "dda_no_ps", "mean_tracking_mm", 0.05)
    ratio("dda_opt_fric", "dda_no_ps", "mean_geometric_mm", 0.08)
    ratio("adept_opt", "adept_no_ps", "max_tracking_mm", 0.05)
    for key in ("mean_tracking_mm", "mean_geometric_mm"):
        v = [cases[c][key] for c in ORDER]
        ok = v[0] > v[1] > v[2] > v[3] >= v[4]
        print(f"check_demo: ordering NO PS > PS > OPT > PS/FRIC >= OPT/FRIC by {key}: "
              f"{' '.join(f'{x:.4g}' for x in v)} {'holds' if ok else 'FAILS'}")
        if not ok:
            out.append(f"target missed: ordering by {key}")
    return out


def smooth_targets(cases: dict, smooth: dict) -> list[str]:
    """The smooth plans' checks; prints each figure, returns the misses."""
    out = []
    for robot in ("dda", "adept"):
        sm = smooth[robot]
        worst = max(sm["rate_violation_10khz"], sm["limit_violation_10khz"])
        print(f"check_demo: smooth {robot} plan x{sm['duration_ratio']:.4f} of bang-bang, largest "
              f"violation at 10 kHz {worst:.2g} (target <= 1e-6)")
        if not worst <= 1e-6:
            out.append(f"target missed: smooth {robot} plan violates a limit by {worst:.3g}")
        if not sm["duration_ratio"] >= 1.0:
            out.append(f"smooth {robot} plan shorter than bang-bang: x{sm['duration_ratio']:.6f}")
    r = smooth["dda"]["duration_ratio"]
    print(f"check_demo: smooth dda duration x{r:.4f} of bang-bang (target <= 1.03)")
    if not r <= 1.03:
        out.append(f"target missed: smooth dda plan x{r:.4f} of bang-bang")
    q = cases["dda_smooth_opt_fric"]["mean_tracking_mm"] / cases["dda_smooth_no_ps"]["mean_tracking_mm"]
    print(f"check_demo: dda_smooth_opt_fric/dda_smooth_no_ps mean_tracking_mm = {100 * q:.2f} % "
          "(target <= 5 %)")
    if not q <= 0.05:
        out.append(f"target missed: dda_smooth_opt_fric mean_tracking_mm is {100 * q:.2f} % of NO PS")
    # what modelling the drive and the interface buys: never worse than without them, and
    # the streamed AdeptOne within issue 13's aim of 20 % of no preshaping's max tracking
    for better, than, key in (("dda_smooth_opt_fric_drive", "dda_smooth_opt_fric", "mean_tracking_mm"),
                              ("adept_stiff_smooth_opt_sent", "adept_stiff_smooth_opt", "max_tracking_mm"),
                              ("adept_stiff_opt_sent", "adept_stiff_opt", "max_tracking_mm")):
        a, b = cases[better][key], cases[than][key]
        print(f"check_demo: {better} {key} {a:.4g} against {than} {b:.4g}")
        if not a <= b:
            out.append(f"{better}: {key} {a:.4g} above {than}'s {b:.4g}")
    for case, base in (("adept_stiff_smooth_opt_sent", "adept_stiff_smooth_no_ps"),
                       ("adept_stiff_opt_sent", "adept_stiff_no_ps")):
        r = cases[case]["max_tracking_mm"] / cases[base]["max_tracking_mm"]
        print(f"check_demo: {case}/{base} max_tracking_mm = {100 * r:.1f} % (aim <= 20 %)")
        if not r <= 0.2:
            out.append(f"aim missed: {case} max_tracking_mm is {100 * r:.1f} % of {base}")
    return out


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
