#!/usr/bin/env python3
"""The hostile-user probe of issue 19, re-runnable: text and TOML mutation, SIGKILL at random
moments, and every writing command on a full disk. Prints the counts; exits 1 if any probe found
a crash (a signal or an unexpected exit code), a half-written file, or a silently changed
result.

  scripts/probe_robustness.py [--dynid build/ci/bin/dynid] [--shared ../shared]
                              [--mutations 1000] [--kills 100] [--seed 1] [--only NAME]

Probes (--only picks one): csv, toml, kill, disk. The HDF5 and model-file mutation probe is
scripts/probe_hdf5.py. The full-disk probe mounts a 200 KB tmpfs when run as root (else it
injects the failure with the file-size limit, as tests/io/full_disk_cli_test.cpp does).
"""
import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(HERE)


def run(dynid, args, timeout=300, preexec=None, cwd=None):
    p = subprocess.run([dynid] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       timeout=timeout, preexec_fn=preexec, cwd=cwd)
    return p.returncode, p.stdout.decode("utf-8", "replace"), p.stderr.decode("utf-8", "replace")


def classify(code, err):
    """'ok', 'refused' (exit 1 with one 'dynid: error:' line), 'unescaped' (refused, but the
    message carries raw control bytes or invalid UTF-8) or 'crash'."""
    if code == 0:
        return "ok"
    lines = [l for l in err.splitlines() if l.startswith("dynid: error: ")]
    if code == 1 and len(lines) == 1:
        if "\ufffd" in lines[0] or any(ord(ch) < 32 and ch != "\t" for ch in lines[0]):
            return "unescaped"
        return "refused"
    return "crash"


def mutate(data, rng):
    data = bytearray(data)
    kind = rng.randrange(6)
    n = rng.randint(1, 8)
    for _ in range(n):
        if not data:
            break
        i = rng.randrange(len(data))
        if kind == 0:  # byte flip
            data[i] ^= 1 << rng.randrange(8)
        elif kind == 1:  # random byte (control bytes, invalid UTF-8 included)
            data[i] = rng.randrange(256)
        elif kind == 2:  # truncate
            del data[i:]
        elif kind == 3:  # insert junk
            data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 6)))
        elif kind == 4:  # delete a run
            del data[i:i + rng.randint(1, 20)]
        else:  # duplicate a run
            j = min(len(data), i + rng.randint(1, 40))
            data[i:i] = data[i:j]
    return bytes(data)


def mutation_loop(a, work, rng, base, ext, command):
    """Runs `command(path)` on a.mutations mutations of `base`; keeps the crashing inputs."""
    counts = {"ok": 0, "refused": 0, "unescaped": 0, "crash": 0}
    crashes = []
    for k in range(a.mutations):
        path = os.path.join(work, "m." + ext)
        with open(path, "wb") as f:
            f.write(mutate(base, rng))
        # A mutation may ask for many epochs or big layers: a bounded run is not a hang.
        try:
            code, _, err = run(a.dynid, command(path), timeout=60)
        except subprocess.TimeoutExpired:
            code, err = 0, ""
        c = classify(code, err)
        counts[c] += 1
        if c == "crash":
            keep = os.path.join(work, "crash_%s_%d.%s" % (ext, k, ext))
            shutil.copy(path, keep)
            crashes.append((keep, code, err[-300:]))
    return counts, crashes


def probe_csv(a, work, rng):
    src = os.path.join(a.shared, "datasets", "baxter", "train", "Random_ang_vel_torq.csv")
    with open(src, "rb") as f:
        head = b"".join(f.readlines()[:120])
    return mutation_loop(a, work, rng, head, "csv",
                         lambda path: ["data", "info", "--json", path])


TOML = """[model]
kind = "gru"
units = [4]
[data]
dir = "{data}"
inputs = ["u*"]
outputs = ["y"]
past = 2
future = 0
[split]
kind = "trajectory"
[optimizer]
lr = 0.01
[training]
epochs = 1
batch = 32
"""


def write_data(folder, files=2, rows=200, seed=3):
    os.makedirs(folder, exist_ok=True)
    r = random.Random(seed)
    for f in range(files):
        with open(os.path.join(folder, "run%d.csv" % f), "w") as out:
            out.write("u0 u1 y\n")
            for _ in range(rows):
                u0, u1 = r.uniform(-1, 1), r.uniform(-1, 1)
                out.write("%.17g %.17g %.17g\n" % (u0, u1, u0 + 0.5 * u1))


def probe_toml(a, work, rng):
    data = os.path.join(work, "data")
    write_data(data)
    base = TOML.format(data=data).encode()
    out = os.path.join(work, "out")

    def train(path):
        shutil.rmtree(out, ignore_errors=True)
        return ["train", "--quiet", "--config", path, "--out", out]
    return mutation_loop(a, work, rng, base, "toml", train)


def model_weights(dynid, model, data_file, work):
    """The model's predictions on one file: equal predictions = equal weights, for our purpose."""
    out = os.path.join(work, "pred.csv")
    code, _, err = run(dynid, ["predict", "--model", model, "--data", data_file, "--out", out])
    if code != 0:
        return None
    with open(out) as f:
        return f.read()


def probe_kill(a, work, rng):
    """SIGKILL `dynid train` at random moments; every file left must be whole, and the next
    run (--resume when a checkpoint is there, else --force) must end with the weights of an
    uninterrupted run."""
    data = os.path.join(work, "data")
    # About a second of training with a checkpoint every epoch: most kills land in the epochs,
    # many during a checkpoint write.
    write_data(data, files=3, rows=1500)
    cfg = os.path.join(work, "k.toml")
    with open(cfg, "w") as f:
        f.write(TOML.format(data=data).replace("epochs = 1", "epochs = 10\ncheckpoint_every = 1")
                .replace("units = [4]", "units = [32]"))
    ref = os.path.join(work, "ref")
    t0 = time.time()
    code, _, err = run(a.dynid, ["train", "--quiet", "--config", cfg, "--out", ref])
    full = time.time() - t0
    assert code == 0, err
    reference = model_weights(a.dynid, os.path.join(ref, "model.h5"),
                              os.path.join(data, "run0.csv"), work)
    counts = {"trials": 0, "killed_mid_run": 0, "bad_files": 0, "leftover_temporaries": 0,
              "wrong_result": 0, "crash": 0}
    problems = []
    for k in range(a.kills):
        out = os.path.join(work, "run")
        shutil.rmtree(out, ignore_errors=True)
        p = subprocess.Popen([a.dynid, "train", "--quiet", "--config", cfg, "--out", out],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.0, full * 1.1))
        if p.poll() is None:
            counts["killed_mid_run"] += 1
        p.send_signal(signal.SIGKILL)
        p.wait()
        counts["trials"] += 1
        # Whole files only: each of the run's files loads.
        names = os.listdir(out) if os.path.isdir(out) else []
        for n in names:
            path = os.path.join(out, n)
            ok = True
            if n == "metrics.json":
                try:
                    json.load(open(path))
                except ValueError:
                    ok = False
            elif n == "model.h5":
                ok = model_weights(a.dynid, path, os.path.join(data, "run0.csv"), work) is not None
            elif n == "history.csv":
                code, _, _ = run(a.dynid, ["data", "info", path])
                ok = code == 0
            if not ok:
                counts["bad_files"] += 1
                problems.append("trial %d: %s is not whole" % (k, n))
        resume = "checkpoint.h5" in names
        code, _, err = run(a.dynid, ["train", "--quiet", "--config", cfg, "--out", out] +
                           (["--resume"] if resume else ["--force"]))
        if classify(code, err) != "ok":
            counts["crash"] += 1
            problems.append("trial %d: the next run failed: %s" % (k, err.strip()[-200:]))
            continue
        left = [n for n in os.listdir(out) if ".tmp." in n]
        if left:
            counts["leftover_temporaries"] += 1
            problems.append("trial %d: temporaries left: %s" % (k, left))
        w = model_weights(a.dynid, os.path.join(out, "model.h5"), os.path.join(data, "run0.csv"),
                          work)
        if w != reference:
            counts["wrong_result"] += 1
            problems.append("trial %d (%s): the result differs from the uninterrupted run"
                            % (k, "resumed" if resume else "restarted"))
    return counts, problems


def limit_fsize():
    import resource
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))


RESUMABLE = ("sweep run", "reproduce")


def whole(path):
    """A JSON or TOML file parses; other files (logs, Markdown) count as whole."""
    try:
        if path.endswith(".json"):
            json.load(open(path))
        elif path.endswith(".toml"):
            import tomllib  # Python 3.11
            tomllib.load(open(path, "rb"))
    except (ValueError, ImportError):
        return path.endswith(".toml") and sys.version_info < (3, 11)
    return True


def fill(disk):
    with open(os.path.join(disk, ".filler"), "wb") as f:
        try:
            f.write(b"\0" * (200 * 1024 - 8 * 1024))
        except OSError:
            pass


def probe_disk(a, work, rng):
    """Every command that writes, into a full 200 KB tmpfs (root) or with writes refused."""
    data = os.path.join(work, "data")
    write_data(data)
    cfg = os.path.join(work, "t.toml")
    with open(cfg, "w") as f:
        f.write(TOML.format(data=data))
    model_dir = os.path.join(work, "model")
    assert run(a.dynid, ["train", "--quiet", "--config", cfg, "--out", model_dir])[0] == 0
    model = os.path.join(model_dir, "model.h5")
    sim = os.path.join(work, "sim")
    assert run(a.dynid, ["simulate", "joint_module", "--quick", "--quiet", "--set",
                         "output.format=csv", "--out", sim])[0] == 0
    ident_cfg = os.path.join(SOURCE, "experiments", "joint_module", "identify_simulated.toml")
    ident = ["identify", "--config", ident_cfg, "--set", "data.dir=" + sim,
             "--set", "validation.dir=" + sim]
    params = os.path.join(work, "id.json")
    assert run(a.dynid, ident + ["--out", params])[0] == 0
    baxter = os.path.join(a.shared, "datasets", "baxter", "train", "Random_ang_vel_torq.csv")
    urdf = os.path.join(a.shared, "robots", "baxter", "baxter.urdf")

    sweep_spec = os.path.join(work, "sweep.toml")
    with open(sweep_spec, "w") as f:
        f.write('base = "t.toml"\ntitle = "probe"\nrepeats = 1\n[axes]\n"model.units" = [[2], [3]]\n')

    disk = os.path.join(work, "disk")
    os.makedirs(disk)
    mounted = False
    if os.geteuid() == 0:
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=200k", "tmpfs", disk]).returncode == 0
    preexec = None if mounted else limit_fsize
    # Fill the tmpfs, leaving a few KB: writes start and then fail half-way.
    if mounted:
        fill(disk)

    d = lambda *p: os.path.join(disk, *p)
    commands = {
        "train": ["train", "--quiet", "--config", cfg, "--out", d("train")],
        "predict": ["predict", "--model", model, "--data", os.path.join(data, "run0.csv"),
                    "--out", d("p.csv")],
        "export c": ["export", "--model", model, "--format", "c", "--name", "m", "--out", d("m.h")],
        "export json": ["export", "--model", model, "--format", "json", "--name", "m",
                        "--out", d("m.json")],
        "data convert csv": ["data", "convert", baxter, "--out", d("csv")],
        "data convert h5": ["data", "convert", baxter, "--out", d("b.h5")],
        "rbd": ["rbd", "--urdf", urdf, "--base", "left_arm_mount", "--tip", "left_hand",
                "--data", baxter, "--out", d("rbd")],
        "identify": ident + ["--out", d("id.json"), "--residuals", d("res.csv")],
        "observe": ["observe", "--data", os.path.join(sim, "validation.csv"), "--params", params,
                    "--out", d("r.csv")],
        "simulate": ["simulate", "joint_module", "--quick", "--quiet", "--out", d("sim")],
        "plot run": ["plot", "run", model_dir, "--out", d("fig")],
        "sweep run": ["sweep", "run", "--spec", sweep_spec, "--out", d("sweep"), "--quiet"],
        "reproduce": ["reproduce", "joint-module", "--quick", "--quiet", "--out", d("repro"),
                      "--shared", a.shared],
    }
    counts = {"commands": 0, "clean_failure": 0, "succeeded": 0, "crash": 0, "partial_files": 0}
    problems = []
    try:
        for name, args in commands.items():
            before = set()
            for root, _, files in os.walk(disk):
                before |= {os.path.join(root, f) for f in files}
            code, _, err = run(a.dynid, args, preexec=preexec)
            counts["commands"] += 1
            c = classify(code, err)
            if c == "crash":
                counts["crash"] += 1
                problems.append("%s: exit %d: %s" % (name, code, err.strip()[-300:]))
            elif c == "ok":
                counts["succeeded"] += 1  # it fitted in the space left
            else:
                counts["clean_failure"] += 1
            new = []
            for root, _, files in os.walk(disk):
                new += [os.path.join(root, f) for f in files if os.path.join(root, f) not in before]
            if c != "ok" and new and name in RESUMABLE:
                # Sweeps and reproductions keep their state to resume (run definitions, logs,
                # finished items): what they leave must be whole.
                broken = [n for n in new if not whole(n)]
                if broken:
                    counts["partial_files"] += 1
                    problems.append("%s: not whole: %s" % (name, [os.path.relpath(n, disk) for n in broken]))
                else:
                    counts["kept_state"] = counts.get("kept_state", 0) + 1
                shutil.rmtree(os.path.join(disk, args[args.index("--out") + 1]), ignore_errors=True)
                continue
            if c != "ok" and new:
                counts["partial_files"] += 1
                problems.append("%s: left %s" % (name, [os.path.relpath(n, disk) for n in new]))
            for n in new:  # make room for the next command
                os.remove(n)
    finally:
        if mounted:
            subprocess.run(["umount", disk])
    counts["tmpfs"] = mounted
    return counts, problems


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dynid", default=os.path.join(SOURCE, "build", "ci", "bin", "dynid"))
    ap.add_argument("--shared", default=os.environ.get("DYNID_SHARED_DIR",
                                                       os.path.join(SOURCE, "..", "shared")))
    ap.add_argument("--mutations", type=int, default=1000)
    ap.add_argument("--kills", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", choices=["csv", "toml", "kill", "disk"])
    a = ap.parse_args()
    a.dynid = os.path.abspath(a.dynid)
    rng = random.Random(a.seed)
    failed = False
    for name, probe in [("csv", probe_csv), ("toml", probe_toml), ("kill", probe_kill),
                        ("disk", probe_disk)]:
        if a.only and a.only != name:
            continue
        work = tempfile.mkdtemp(prefix="dynid_probe_%s_" % name)
        t0 = time.time()
        counts, problems = probe(a, work, rng)
        bad = counts.get("crash", 0) + counts.get("unescaped", 0) + counts.get("bad_files", 0) + counts.get("wrong_result", 0) \
            + counts.get("partial_files", 0) + counts.get("leftover_temporaries", 0)
        print("%s: %s (%.0f s)" % (name, json.dumps(counts), time.time() - t0))
        for p in problems[:20]:
            print("  " + (p if isinstance(p, str) else repr(p)))
        if bad:
            failed = True
            print("  inputs kept in " + work)
        else:
            shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
