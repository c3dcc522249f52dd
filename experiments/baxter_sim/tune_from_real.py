#!/usr/bin/env python3
"""Identifies the elastic-Baxter simulator's joint terms from the real recordings.

The simulated arm is (M(q) + diag(a)) q̈ + C q̇ + g + ξ = τ_s with the URDF's inertias, a per-joint
armature a (a correction of the inertia about each joint axis; negative where the URDF's is too
large) and ξ = f_c tanh(q̇/ε) + f_v q̇ + k q + c. With the URDF's rigid-body torques τ_RBD fixed,
each joint's residual of the real commanded torques is linear in the unknowns:

    τ_j − τ_RBD,j = a_j q̈_j + f_c,j tanh(q̇_j/ε) + f_v,j q̇_j + c_j (+ k q_j on s1 only)

solved per joint by bounded least squares over the 12 training files (scipy.optimize.lsq_linear,
f_c ≥ 0 and f_v ≥ 0: friction must dissipate; the unbounded fit makes f_v negative on s0, e0,
e1). The printed values are the defaults of src/sim/elastic_baxter.cpp (kArmature, kCoulomb,
kViscous, kSpring, kOffset).

Usage (from the repository root, after a release build):
  build/ci/bin/dynid rbd --urdf $DYNID_SHARED_DIR/robots/baxter/baxter.urdf --base base \
      --data $DYNID_SHARED_DIR/datasets/baxter/train --out /tmp/baxter_rbd --filter-hz 10 \
      --on-bad-row skip
  /usr/bin/python3 experiments/baxter_sim/tune_from_real.py /tmp/baxter_rbd
"""
import glob
import json
import os
import sys

import numpy as np

EPS = 0.02  # ε of tanh(q̇/ε), the simulator's joints.sign_epsilon
JOINTS = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]


def load(path):
    with open(path) as f:
        header = f.readline().replace(",", " ").split()
    data = np.genfromtxt(path, skip_header=1, delimiter="," if "," in open(path).readline() else None,
                         invalid_raise=False)
    return header, data


def main():
    folder = sys.argv[1]
    files = sorted(glob.glob(os.path.join(folder, "*_ang_vel_torq.csv")))
    if not files:
        sys.exit(f"{folder}: no *_ang_vel_torq.csv files (run `dynid rbd ... --out {folder}`)")
    rows = {j: [] for j in JOINTS}
    for path in files:
        header, data = load(path)
        data = data[~np.isnan(data).any(axis=1)]
        col = {name: i for i, name in enumerate(header)}
        dt = 0.0100301  # the reader's pooled estimate over the 12 files (docs/data.md)
        for j in JOINTS:
            q = data[:, col[f"ang_left_{j}"]]
            qd = data[:, col[f"vel_left_{j}"]]
            tau = data[:, col[f"torq_left_{j}"]]
            rbd = data[:, col[f"tau_rbd_left_{j}"]]
            # q̈ as dynid rbd --filter-hz 10 computes it is inside τ_RBD; recompute it here the
            # same way for the B column (central differences of the low-passed velocity).
            from scipy.signal import butter, filtfilt
            b, a = butter(2, 10.0 / (0.5 / dt))
            qdd = np.gradient(filtfilt(b, a, qd), dt, edge_order=2)
            rows[j].append((q, qd, qdd, tau - rbd))
    result = {}
    for j in JOINTS:
        q, qd, qdd, r = (np.concatenate([x[k] for x in rows[j]]) for k in range(4))
        cols = [qdd, np.tanh(qd / EPS), qd, np.ones_like(q)]
        names = ["armature", "coulomb", "viscous", "offset"]
        if j == "s1":
            cols.append(q)
            names.append("spring")
        A = np.stack(cols, axis=1)
        lower = [0.0, 0.0, 0.0, -np.inf] + ([-np.inf] if j == "s1" else [])
        from scipy.optimize import lsq_linear
        x = lsq_linear(A, r, bounds=(lower, [np.inf] * len(lower)), method="bvls").x
        fit = dict(zip(names, x))
        fit.setdefault("spring", 0.0)
        res = r - A @ x
        fit["rms_before"] = float(np.sqrt(np.mean(r ** 2)))
        fit["rms_after"] = float(np.sqrt(np.mean(res ** 2)))
        result[j] = {k: float(v) for k, v in fit.items()}
    print(json.dumps(result, indent=2))
    for key in ["armature", "coulomb", "viscous", "spring", "offset"]:
        print(f"{key:8s} = {{" + ", ".join(f"{result[j][key]:.4g}" for j in JOINTS) + "}")


if __name__ == "__main__":
    main()
