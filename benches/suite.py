#!/usr/bin/env python3
"""Run the ik-bench suite through the ik-playground CLI, judge it with verify.py, and print the
tables for README.md beside the peers of ../shared/bench/PEERS.md.

    python3 benches/suite.py                   # release binary, whole suite, 5 ms restart budget
    python3 benches/suite.py --check           # also fail (exit 1) if a correctness bar is missed
    python3 benches/suite.py --chains panda ur5 --budget-ms 5

Correctness bars (--check): single-seed solve rate >= the best single-search peer row, solve
rate with restarts >= 99.9 % (99 % on snake1000), and tracking with 4 iterations per frame:
mean error on reachable frames <= 0.05 mm, maximum error <= 31 mm, no limit violations.
Timing bars (reported, never checked: times are for benchmarks, not tests): median us per solve
with restarts <= half the fastest peer that solves >= 99 % of the chain.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CHAINS = ["planar2", "lecture4", "ur5", "panda", "snake10", "snake100", "snake1000", "humanoid"]
TRACKS = ["panda", "snake100", "humanoid"]
TRACK_US_BAR = {"panda": 5.0, "snake100": 50.0, "humanoid": 25.0}


def parse_peers(path):
    """Solve rows and track rows of PEERS.md as dicts."""
    solve, track = [], []
    section = None
    with open(path) as f:
        for line in f:
            if line.startswith("### Solve"):
                section = "solve"
            elif line.startswith("### Tracking"):
                section = "track"
            elif line.startswith("### "):
                section = None
            if not line.startswith("|") or "---" in line or section is None:
                continue
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells[0] == "chain":
                continue
            num = lambda s: float(s.rstrip("%")) if re.match(r"^-?[0-9.e+]+%?$", s) else None
            if section == "solve":
                solve.append({"chain": cells[0], "solver": cells[1], "cases": int(cells[2]),
                              "rate": num(cells[3]), "median_us": num(cells[5])})
            else:
                track.append({"chain": cells[0], "solver": cells[1], "reach_mean_mm": num(cells[5]),
                              "err_max_mm": num(cells[4]), "dq_mean": num(cells[6]), "us": num(cells[10])})
    return solve, track


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stderr))
    return r.stdout


def verify(verify_py, args):
    return json.loads(run([sys.executable, verify_py] + args + ["--json"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "ik-playground"))
    ap.add_argument("--shared", default=os.path.join(ROOT, "..", "shared"))
    ap.add_argument("--budget-ms", type=float, default=5.0)
    ap.add_argument("--solver", default=None)
    ap.add_argument("--chains", nargs="*", default=CHAINS)
    ap.add_argument("--out-dir", default=None)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--methods", nargs="*", default=None,
                    help="instead: every given method (default: all) on every chain, beside the peers of its kind")
    a = ap.parse_args()
    suite = os.path.join(a.shared, "bench", "suite")
    verify_py = os.path.join(a.shared, "bench", "verify.py")
    peers_solve, peers_track = parse_peers(os.path.join(a.shared, "bench", "PEERS.md"))
    out = a.out_dir or tempfile.mkdtemp(prefix="ik-suite-")
    os.makedirs(out, exist_ok=True)
    if a.methods is not None:
        return methods_table(a, suite, verify_py, peers_solve, out)
    solver = ["--solver", a.solver] if a.solver else []
    failures = []

    print("### Solve (verify.py; restarts: %g ms budget per case)\n" % a.budget_ms)
    print("| chain | single seed | best single-search peer | with restarts | median µs (restarts) | p95 µs | bar: ½ fastest ≥99 % peer | median iters |")
    print("|---|---:|---|---:|---:|---:|---|---:|")
    for chain in a.chains:
        targets = os.path.join(suite, chain + ".targets.json")
        single = os.path.join(out, chain + ".single.json")
        restart = os.path.join(out, chain + ".restarts.json")
        run([a.bin, "bench", targets, "--out", single] + solver)
        run([a.bin, "bench", targets, "--restarts", "--budget-ms", str(a.budget_ms), "--out", restart] + solver)
        rs = verify(verify_py, [targets, single])
        rr = verify(verify_py, [targets, restart])
        rows = [p for p in peers_solve if p["chain"] == chain]
        singles = [p for p in rows if not p["solver"].endswith("-s100") and p["rate"] is not None]
        best_single = max(singles, key=lambda p: p["rate"]) if singles else None
        fast = [p for p in rows if p["rate"] is not None and p["rate"] >= 99.0 and p["median_us"] is not None]
        fastest = min(fast, key=lambda p: p["median_us"]) if fast else None
        bar_us = fastest["median_us"] / 2 if fastest else None
        need_single = best_single["rate"] if best_single else 0.0
        need_restart = 99.0 if chain == "snake1000" else 99.9
        s_rate, r_rate = 100 * rs["rate"], 100 * rr["rate"]
        if s_rate + 1e-9 < need_single:
            failures.append("%s: single-seed %.1f%% < %.1f%%" % (chain, s_rate, need_single))
        if r_rate + 1e-9 < need_restart:
            failures.append("%s: restarts %.1f%% < %.1f%%" % (chain, r_rate, need_restart))
        time_ok = bar_us is None or rr["median_us"] <= bar_us
        print("| %s | %.1f %% | %s | %.1f %% | %.1f %s | %.1f | %s | %s |" % (
            chain, s_rate,
            "%s %.1f %%" % (best_single["solver"], best_single["rate"]) if best_single else "-",
            r_rate, rr["median_us"], "" if time_ok else "(over)", rr["p95_us"],
            "≤ %.1f (%s %.1f)" % (bar_us, fastest["solver"], fastest["median_us"]) if fastest else "-",
            "%g" % rr["median_iterations"]))

    print("\n### Tracking (4 iterations per frame, warm-started; verify.py --track)\n")
    print("| chain | reachable-frames err mean mm | err max mm | mean \\|Δq\\| rad/frame | max \\|Δq\\| | limit viol. | median µs/frame | bars |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    for chain in TRACKS:
        if chain not in a.chains:
            continue
        track = os.path.join(suite, chain + ".track.json")
        frames = os.path.join(out, chain + ".frames.json")
        run([a.bin, "track", track, "--iterations", "4", "--out", frames] + solver)
        r = verify(verify_py, ["--track", track, frames])
        reach, emax = 1000 * r["err_reach_mean"], 1000 * r["err_max"]
        if reach > 0.05:
            failures.append("%s track: reachable mean %.4f mm > 0.05 mm" % (chain, reach))
        if emax > 31.0:
            failures.append("%s track: max error %.2f mm > 31 mm" % (chain, emax))
        if r["limit_violations"]:
            failures.append("%s track: %d limit violations" % (chain, r["limit_violations"]))
        print("| %s | %.4f | %.2f | %.4f | %.3f | %d | %.2f | ≤ 0.05, ≤ 31, ≤ 0.015, ≤ %g µs |" % (
            chain, reach, emax, r["dq_mean"], r["dq_max"], r["limit_violations"], r["median_us_frame"],
            TRACK_US_BAR[chain]))
    print("\nresults in", out)
    if a.check and failures:
        print("\nFAILED:\n  " + "\n  ".join(failures))
        sys.exit(1)


# The peer rows closest in kind to each of our methods (PEERS.md solver-name prefixes).
KIN = {
    "lm": ["rtb-LM"],
    "dls": ["pin-clik", "rtb-NR", "k-jac"],
    "jt": ["rtb-NR", "k-jac"],
    "pinv": ["rtb-NR", "k-jac"],
    "sdls": ["pin-clik", "rtb-NR", "k-jac"],
    "ccd": [],
    "fabrik": [],
    "two-bone": [],
}


def methods_table(a, suite, verify_py, peers_solve, out):
    names = a.methods or list(KIN)
    print("### Every method (verify.py; single seed, and restarts with a %g ms budget)\n" % a.budget_ms)
    print("| method | chain | single seed | median µs | with restarts | median µs | closest peers in kind (single / restarts) |")
    print("|---|---|---:|---:|---:|---:|---|")
    for m in names:
        for chain in a.chains:
            targets = os.path.join(suite, chain + ".targets.json")
            single = os.path.join(out, "%s.%s.single.json" % (m, chain))
            restart = os.path.join(out, "%s.%s.restarts.json" % (m, chain))
            r1 = subprocess.run([a.bin, "bench", targets, "--solver", m, "--out", single], capture_output=True, text=True)
            if r1.returncode != 0:
                print("| %s | %s | — | — | — | — | cannot: %s |" % (m, chain, r1.stderr.strip().split(": ")[-1]))
                continue
            run([a.bin, "bench", targets, "--solver", m, "--restarts", "--budget-ms", str(a.budget_ms), "--out", restart])
            rs = verify(verify_py, [targets, single])
            rr = verify(verify_py, [targets, restart])
            peers = [p for p in peers_solve if p["chain"] == chain and any(p["solver"].startswith(k) for k in KIN.get(m, []))]
            p1 = [p for p in peers if not p["solver"].endswith("-s100")]
            p100 = [p for p in peers if p["solver"].endswith("-s100")] or p1
            fmt = lambda ps: ", ".join("%s %.1f%% @%.0f" % (p["solver"], p["rate"], p["median_us"]) for p in ps) or "-"
            print("| %s | %s | %.1f %% | %.1f | %.1f %% | %.1f | %s / %s |" % (
                m, chain, 100 * rs["rate"], rs["median_us"], 100 * rr["rate"], rr["median_us"], fmt(p1), fmt(p100)))
    print("\nresults in", out)


if __name__ == "__main__":
    main()
