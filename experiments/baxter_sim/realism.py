#!/usr/bin/env python3
"""The elastic-Baxter realism table: RMS of the commanded torque per joint, real vs simulated,
over the files two folders share (simulated along the real files' joint paths, realism.toml).

Usage:
  build/ci/bin/dynid simulate elastic_baxter --config experiments/baxter_sim/realism.toml \
      --out runs/baxter_realism
  /usr/bin/python3 experiments/baxter_sim/realism.py runs/baxter_realism $DYNID_SHARED_DIR/datasets/baxter/train
"""
import glob
import os
import sys

import numpy as np

JOINTS = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]


def torques(path):
    with open(path) as f:
        first = f.readline()
    delim = "," if "," in first else None
    header = first.replace(",", " ").split()
    data = np.genfromtxt(path, skip_header=1, delimiter=delim, invalid_raise=False)
    data = data[~np.isnan(data).any(axis=1)]
    return np.stack([data[:, header.index(f"torq_left_{j}")] for j in JOINTS], axis=1)


def main():
    sim_dir, real_dir = sys.argv[1], sys.argv[2]
    sims, reals = [], []
    for sim in sorted(glob.glob(os.path.join(sim_dir, "*.csv"))):
        real = os.path.join(real_dir, os.path.basename(sim))
        if os.path.exists(real):
            sims.append(torques(sim))
            reals.append(torques(real))
    if not sims:
        sys.exit("no file in both folders")
    s, r = np.concatenate(sims), np.concatenate(reals)
    rms_s, rms_r = np.sqrt((s ** 2).mean(0)), np.sqrt((r ** 2).mean(0))
    print(f"{len(sims)} files, {len(r)} real and {len(s)} simulated samples")
    print("| joint | " + " | ".join(JOINTS) + " |")
    print("|---|" + "---|" * len(JOINTS))
    print("| real RMS [Nm] | " + " | ".join(f"{v:.3f}" for v in rms_r) + " |")
    print("| simulated RMS [Nm] | " + " | ".join(f"{v:.3f}" for v in rms_s) + " |")
    print("| simulated / real | " + " | ".join(f"{v:.3f}" for v in rms_s / rms_r) + " |")
    worst = np.max(np.abs(rms_s / rms_r - 1))
    print(f"largest mismatch: {100 * worst:.1f}% ({'within' if worst <= 0.3 else 'outside'} 30%)")


if __name__ == "__main__":
    main()
