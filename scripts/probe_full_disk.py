#!/usr/bin/python3
"""Full-disk probe of dynid's HDF5 writes (issue 19), on a small tmpfs (needs root for mount).

For each HDF5 write - train's checkpoint.h5 (checkpoint_every = 1) and model.h5 (train without
checkpoints), `data convert` to .h5 - the output
goes to a 200 KB tmpfs pre-filled to each of --steps levels (the last --span KB), so the write meets a full disk at
a different point each time. Every run must end with exit 0 (and a file that reads back) or
exit 1 with one line naming the file; no crash, no temporary or partial HDF5 file left.
Usage: scripts/probe_full_disk.py --dynid build/ci/bin/dynid [--steps 80] [--span 120]
"""

import argparse
import glob
import os
import subprocess
import sys
import tempfile

from probe_common import READ_ALL, checkpointing_toml, recording_path, run

SIZE_KB = 200


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dynid", required=True)
    ap.add_argument("--steps", type=int, default=80, help="fill levels per command")
    ap.add_argument("--span", type=int, default=120, help="KB of free space at the first level")
    a = ap.parse_args()
    dynid = os.path.abspath(a.dynid)
    if os.geteuid() != 0:
        print("probe_full_disk: needs root for mount -t tmpfs; skipped")
        return 0
    work = tempfile.mkdtemp(prefix="dynid-full-")
    disk = os.path.join(work, "disk")
    os.makedirs(disk)
    recording = recording_path()
    toml = os.path.join(work, "ck.toml")
    with open(toml, "w") as f:
        f.write(checkpointing_toml(3))
    plain = os.path.join(work, "plain.toml")  # no checkpoints: model.h5 meets the full disk
    with open(plain, "w") as f:
        f.write(checkpointing_toml(3).replace(
            "checkpoint_every = 1", "checkpoint_every = 0"))
    commands = {
        "train": lambda out: [dynid, "train", "--config", toml, "--out", out, "--force"],
        "train (no checkpoint)": lambda out: [dynid, "train", "--config", plain, "--out", out,
                                              "--force"],
        "data convert": lambda out: [dynid, "data", "convert", recording, "--on-bad-row", "skip",
                                     "--columns", "ang_left_s0", "--out", out + ".h5"],
    }
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={SIZE_KB}k", "tmpfs", disk], check=True)
    bad = 0
    try:
        for name, cmd_for in commands.items():
            counts = {"ok": 0, "refused": 0, "crash": 0, "left": 0, "unreadable": 0, "other": 0}
            messages = set()
            for step in range(a.steps):
                for p in glob.glob(os.path.join(disk, "*")) + glob.glob(os.path.join(disk, ".*")):
                    subprocess.run(["rm", "-rf", p])
                # The last `span` KB of the disk in equal steps: every write meets the end of it.
                fill_kb = SIZE_KB - a.span + a.span * step // a.steps
                with open(os.path.join(disk, "fill"), "wb") as f:
                    try:
                        f.write(b"\0" * (fill_kb * 1024))
                    except OSError:
                        pass
                out = os.path.join(disk, "out")
                rc, stdout, err = run(cmd_for(out), timeout=600)
                lines = [l for l in err.strip().splitlines() if "error" in l]
                if rc < 0:
                    counts["crash"] += 1
                elif rc == 0:
                    counts["ok"] += 1
                    trained = name.startswith("train")
                    model = os.path.join(out, "model.h5") if trained else out + ".h5"
                    check = ([dynid, "eval", "--model", model, "--data", recording,
                              "--on-bad-row", "skip"] if trained else
                             [dynid, "data", "info", model])
                    if run(check, timeout=600)[0] != 0:
                        counts["unreadable"] += 1
                elif rc == 1 and len(lines) == 1 and "No space left on device" in lines[0]:
                    counts["refused"] += 1
                    messages.add(lines[0].replace(disk, "DISK"))
                else:
                    counts["other"] += 1
                    messages.add(f"rc {rc}: " + err.strip()[-200:].replace(disk, "DISK"))
                left = [p for p in glob.glob(os.path.join(disk, "**", "*"), recursive=True) +
                        glob.glob(os.path.join(disk, "**", ".*"), recursive=True)
                        if ".tmp." in os.path.basename(p)]
                # Any HDF5 file left must be complete: h5py reads every dataset (checksums).
                for h5 in glob.glob(os.path.join(disk, "**", "*.h5"), recursive=True):
                    if run(["/usr/bin/python3", "-c", READ_ALL, h5], timeout=600)[0] != 0:
                        left.append(h5 + " (unreadable)")
                if left:
                    counts["left"] += 1
                    messages.add("left: " + " ".join(os.path.basename(p) for p in left))
            print(f"{name}: {a.steps} fill levels: " +
                  ", ".join(f"{k} {v}" for k, v in counts.items()))
            for m in sorted(messages):
                print(f"  {m}")
            bad += counts["crash"] + counts["left"] + counts["unreadable"] + counts["other"]
    finally:
        subprocess.run(["umount", disk])
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
