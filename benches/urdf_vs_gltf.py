#!/usr/bin/env python3
"""A solve on a URDF chain against the same chain exported as glTF, on the same targets.

    python3 benches/urdf_vs_gltf.py [--cases 300] [--rounds 3] [--budget-ms 5]

The shared Franka Panda URDF (../shared/urdf, beside the project) is exported with the
project's own `export --joints-only --lock panda_finger_joint1` (fingers locked) to an ik-bench/1
chain; seeded random poses inside the limits give pose targets on `panda_link8` through
Pinocchio's FK (an independent reader of the URDF). `bench` then solves the same cases on both
chains, alternating them round by round in the same minutes (single seed, and with restarts),
and the answers are judged independently: the glTF ones by ../shared/bench/verify.py, the URDF
ones by Pinocchio's FK of the returned pose. Prints the solve rates and median µs per solve.
Needs numpy and Pinocchio (`python3 -m pip install numpy pin`).
"""
import argparse
import json
import math
import os
import random
import statistics
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared"))
URDF = os.path.join(SHARED, "urdf/example-robot-data/robots/panda_description/urdf/panda.urdf")
VERIFY = os.path.join(SHARED, "bench/verify.py")
ARM = ["panda_joint%d" % k for k in range(1, 8)]
EFFECTOR = "panda_link8"
TOL_P, TOL_O = 1e-5, 1e-4


def targets(model, n, seed):
    """Cases as ik-bench/1 wants them: seed, pose target on the effector, solution."""
    data = model.createData()
    rng = random.Random(seed)
    ids = [model.getJointId(j) for j in ARM]
    lo = [model.lowerPositionLimit[model.joints[i].idx_q] for i in ids]
    hi = [model.upperPositionLimit[model.joints[i].idx_q] for i in ids]
    frame = model.getFrameId(EFFECTOR, pin.FrameType.BODY)
    cases = []
    for _ in range(n):
        sol = [round(rng.uniform(a, b), 12) for a, b in zip(lo, hi)]
        start = [round(rng.uniform(a, b), 12) for a, b in zip(lo, hi)]
        q = pin.neutral(model)
        for i, v in zip(ids, sol):
            q[model.joints[i].idx_q] = v
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        m = data.oMf[frame]
        quat = pin.Quaternion(m.rotation)
        o = [quat.x, quat.y, quat.z, quat.w]
        if o[3] < 0:
            o = [-x for x in o]
        cases.append({"seed": start, "solution": sol,
                      "targets": [{"position": m.translation.tolist(), "orientation": o}]})
    return cases


def judge_urdf(model, cases, solutions):
    """How many URDF solutions Pinocchio's FK finds within the tolerances and the limits."""
    data = model.createData()
    ids = [model.getJointId(j) for j in ARM]
    frame = model.getFrameId(EFFECTOR, pin.FrameType.BODY)
    ok = 0
    for case, s in zip(cases, solutions):
        if s is None:
            continue
        q = pin.neutral(model)
        inside = True
        for i, v in zip(ids, s):
            k = model.joints[i].idx_q
            inside &= model.lowerPositionLimit[k] - 1e-9 <= v <= model.upperPositionLimit[k] + 1e-9
            q[k] = v
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        m = data.oMf[frame]
        t = case["targets"][0]
        ep = np.linalg.norm(m.translation - np.array(t["position"]))
        x, y, z, w = t["orientation"]
        R = pin.Quaternion(w, x, y, z).toRotationMatrix()
        eo = np.linalg.norm(pin.log3(m.rotation.T @ R))
        ok += bool(inside and ep <= TOL_P and eo <= TOL_O)
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=os.path.join(ROOT, "target/release/ik-playground"))
    ap.add_argument("--cases", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--budget-ms", type=float, default=5.0)
    a = ap.parse_args()
    model = pin.buildModelFromUrdf(URDF)
    tmp = tempfile.mkdtemp(prefix="urdf-vs-gltf-")
    chain = os.path.join(tmp, "panda_arm.gltf")
    subprocess.run([a.bin, "export", URDF, "--lock", "panda_finger_joint1", "--joints-only",
                    "--out", chain], check=True, capture_output=True)
    cases = targets(model, a.cases, 0x5eed)
    files = {}
    for kind, name in [("urdf", URDF), ("gltf", "panda_arm.gltf")]:
        t = {"format": "ik-bench/1", "chain": name, "effectors": [EFFECTOR], "mode": "pose",
             "dofs": ARM, "tolerance": {"position": TOL_P, "orientation": TOL_O}, "cases": cases}
        files[kind] = os.path.join(tmp, "%s.targets.json" % kind)
        with open(files[kind], "w") as f:
            json.dump(t, f)
    rows = []
    for restarts in (False, True):
        times = {"urdf": [], "gltf": []}
        solved = {"urdf": [], "gltf": []}
        for _ in range(a.rounds):
            for kind in ("urdf", "gltf"):  # alternated, in the same minutes
                out = os.path.join(tmp, "%s.solutions.json" % kind)
                cmd = [a.bin, "bench", files[kind], "--out", out,
                       "--allow-dir", os.path.dirname(URDF)]
                if restarts:
                    cmd += ["--restarts", "--budget-ms", str(a.budget_ms)]
                r = subprocess.run(cmd, capture_output=True, text=True)
                if r.returncode != 0:
                    sys.exit("%s: %s" % (" ".join(cmd), r.stderr.strip()))
                with open(out) as f:
                    sol = json.load(f)
                times[kind].append(statistics.median(sol["times_us"]))
                if kind == "gltf":
                    v = subprocess.run([sys.executable, VERIFY, files[kind], out, "--json"],
                                       capture_output=True, text=True, check=True)
                    solved[kind].append(json.loads(v.stdout)["solved"])
                else:
                    solved[kind].append(judge_urdf(model, cases, sol["solutions"]))
        for kind in ("urdf", "gltf"):
            rows.append((kind, restarts, min(solved[kind]), statistics.median(times[kind])))
    print("| chain | restarts | solved (judge) | median µs per solve (median of %d rounds) |" % a.rounds)
    print("|---|---|---|---|")
    for kind, restarts, ok, us in rows:
        judge = "Pinocchio" if kind == "urdf" else "verify.py"
        print("| panda %s | %s | %d / %d (%s) | %.1f |" % (
            kind.upper(), "%g ms" % a.budget_ms if restarts else "no", ok, a.cases, judge, us))


if __name__ == "__main__":
    main()
