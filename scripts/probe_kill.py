#!/usr/bin/python3
"""SIGKILL probe of dynid's HDF5 writes (issue 19): `dynid train` (checkpoint every epoch) and
`dynid data convert` to .h5 are killed at random moments (seeded); afterwards every HDF5 file
under the output must be complete (h5py reads every dataset, which verifies the checksums).
Temporary files (.NAME.tmp.PID.N) a kill leaves are counted, not failures (the next run
sweeps them).
Usage: scripts/probe_kill.py --dynid build/ci/bin/dynid [--trials 100] [--seed 1]
"""

import argparse
import glob
import os
import random
import subprocess
import sys
import tempfile
import time

from probe_common import READ_ALL, checkpointing_toml, recording_path



def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dynid", required=True)
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    dynid = os.path.abspath(a.dynid)
    rng = random.Random(a.seed)
    work = tempfile.mkdtemp(prefix="dynid-kill-")
    recording = recording_path()
    toml = os.path.join(work, "ck.toml")
    with open(toml, "w") as f:
        f.write(checkpointing_toml(6))
    commands = {
        "train": lambda out: [dynid, "train", "--config", toml, "--out", out, "--force"],
        "data convert": lambda out: [dynid, "data", "convert", recording, "--on-bad-row", "skip",
                                     "--out", os.path.join(out, "d.h5")],
    }
    bad = 0
    for name, cmd_for in commands.items():
        # How long an uninterrupted run takes: kills fall uniformly inside it.
        out = os.path.join(work, "calibrate")
        os.makedirs(out, exist_ok=True)
        t0 = time.monotonic()
        subprocess.run(cmd_for(out), capture_output=True, check=True)
        span = time.monotonic() - t0
        counts = {"killed": 0, "finished": 0, "complete h5": 0, "damaged h5": 0, "temporaries": 0}
        for trial in range(a.trials):
            out = os.path.join(work, f"{name.replace(' ', '_')}-{trial}")
            os.makedirs(out, exist_ok=True)
            p = subprocess.Popen(cmd_for(out), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
            time.sleep(rng.uniform(0.0, span))
            if p.poll() is None:
                p.kill()
                counts["killed"] += 1
            else:
                counts["finished"] += 1
            p.wait()
            for h5 in glob.glob(os.path.join(out, "*.h5")):
                ok = subprocess.run(["/usr/bin/python3", "-c", READ_ALL, h5],
                                    capture_output=True).returncode == 0
                counts["complete h5" if ok else "damaged h5"] += 1
                if not ok:
                    print(f"  damaged: {h5}")
            counts["temporaries"] += len(glob.glob(os.path.join(out, ".*.tmp.*")))
        print(f"{name}: {a.trials} trials over {span:.2f} s: " +
              ", ".join(f"{k} {v}" for k, v in counts.items()))
        bad += counts["damaged h5"]
    print(f"files kept in {work}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
