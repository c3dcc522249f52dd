#!/usr/bin/python3
"""Mutation probe of dynid's HDF5 readers (issue 19).

Writes a small model (dynid train) and a small HDF5 data file (dynid data convert), then runs
N mutated copies of each (byte flips, truncations, inserted bytes; seeded) through
`dynid eval` (models) and `dynid data info` (data files) and counts:
  crash     the program died of a signal (or a sanitizer report)
  changed   exit 0 but the output differs from the unmutated file's
  same      exit 0 and the same output (the mutation hit unused bytes)
  refused   exit 1 with a one-line message naming the file
  other     any other exit status or a refusal that does not name the file
Usage: scripts/probe_hdf5.py --dynid build/ci/bin/dynid [--n 1000] [--seed 1] [--work DIR]
           [--model FILE.h5] [--data FILE.h5]
Exits 1 if any mutated file crashed or was accepted with changed output.
"""

import argparse
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile

from probe_common import recording_path, run, train_toml

TRAIN_TOML_TAIL = """[split]
kind = "shuffle"
train_fraction = 0.8
seed = 1
[normalization]
inputs = "zscore"
outputs = "zscore"
[optimizer]
kind = "adam"
lr = 1e-3
[training]
epochs = 2
batch = 32
seed = 1
threads = 1
"""


def mutate(data, rng):
    b = bytearray(data)
    kind = rng.choice(["flip", "flip", "byte", "truncate", "insert", "zero"])
    if kind == "flip":  # 1 to 4 single-bit flips
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
    elif kind == "byte":  # 1 to 8 random bytes
        for _ in range(rng.randint(1, 8)):
            b[rng.randrange(len(b))] = rng.randrange(256)
    elif kind == "truncate":
        b = b[:rng.randrange(len(b))]
    elif kind == "insert":
        i = rng.randrange(len(b))
        b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    else:  # a run of zeros
        i = rng.randrange(len(b))
        n = rng.randint(1, 64)
        b[i:i + n] = bytes(min(n, len(b) - i))
    return bytes(b), kind


def classify(rc, out, err, baseline, path):
    if rc < 0 or "Sanitizer" in err or "runtime error" in err:
        return "crash"
    if rc == 0:  # outputs name the file: compare them without its name
        return "same" if out.replace(path, "FILE") == baseline else "changed"
    lines = [l for l in err.strip().splitlines() if l]
    if rc == 1 and len(lines) == 1 and path in lines[0]:
        return "refused"
    return "other"


def probe(name, original, cmd_for, n, rng, work, verbose):
    baseline_path = os.path.join(work, name + "-base.h5")
    with open(baseline_path, "wb") as f:
        f.write(original)
    rc, baseline, err = run(cmd_for(baseline_path))
    baseline = baseline.replace(baseline_path, "FILE")
    if rc != 0:
        sys.exit(f"probe: the unmutated {name} file fails: {err}")
    counts = {k: 0 for k in ("crash", "changed", "same", "refused", "other")}
    examples = {}
    reasons = {}
    path = os.path.join(work, name + "-mutant.h5")
    for i in range(n):
        data, kind = mutate(original, rng)
        with open(path, "wb") as f:
            f.write(data)
        try:
            rc, out, err = run(cmd_for(path))
            c = classify(rc, out, err, baseline, path)
        except subprocess.TimeoutExpired:
            c, err = "other", "timeout"
        counts[c] += 1
        if c == "refused":  # the message without the file name and numbers
            r = re.sub(r"[0-9]+", "N", err.strip().split(path, 1)[-1])[:90]
            reasons[r] = reasons.get(r, 0) + 1
        if c in ("crash", "changed", "other"):
            keep = os.path.join(work, f"{name}-{c}-{i}.h5")
            shutil.copyfile(path, keep)
            examples.setdefault(c, []).append((keep, kind, err.strip()[-300:]))
        if verbose and c != "refused":
            print(f"{name} {i} {kind}: {c} {err.strip()[-200:]}")
    return counts, examples, reasons


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dynid", required=True)
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", default=None, help="folder for the files (default: a temp folder)")
    ap.add_argument("--model", help="model file to mutate (default: train one)")
    ap.add_argument("--data", help="HDF5 data file to mutate (default: convert one)")
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args()
    dynid = os.path.abspath(a.dynid)
    work = a.work or tempfile.mkdtemp(prefix="dynid-probe-")
    os.makedirs(work, exist_ok=True)
    recording = recording_path()

    model = a.model
    if model is None:
        toml = os.path.join(work, "small.toml")
        with open(toml, "w") as f:
            f.write(train_toml(TRAIN_TOML_TAIL))
        rc, out, err = run([dynid, "train", "--config", toml, "--out",
                            os.path.join(work, "run"), "--force"], timeout=600)
        if rc != 0:
            sys.exit(f"probe: train failed: {err}")
        model = os.path.join(work, "run", "model.h5")
    data = a.data
    if data is None:
        data = os.path.join(work, "data.h5")
        rc, out, err = run([dynid, "data", "convert", recording, "--on-bad-row", "skip",
                            "--out", data])
        if rc != 0:
            sys.exit(f"probe: data convert failed: {err}")

    rng = random.Random(a.seed)
    with open(model, "rb") as f:
        model_bytes = f.read()
    with open(data, "rb") as f:
        data_bytes = f.read()
    results = {}
    results["model"] = probe("model", model_bytes,
                             lambda p: [dynid, "eval", "--model", p, "--data", recording,
                                        "--on-bad-row", "skip", "--json"],
                             a.n, rng, work, a.verbose)
    results["data"] = probe("data", data_bytes, lambda p: [dynid, "data", "info", p],
                            a.n, rng, work, a.verbose)
    bad = 0
    for name, (counts, examples, reasons) in results.items():
        print(f"{name}: {a.n} mutants: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
        for r, k in sorted(reasons.items(), key=lambda x: -x[1])[:8]:
            print(f"  refused {k}: ...{r}")
        for c, ex in examples.items():
            for keep, kind, err in ex[:3]:
                print(f"  {c}: {keep} ({kind}): {err}")
        bad += counts["crash"] + counts["changed"]
    print(f"files kept in {work}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
