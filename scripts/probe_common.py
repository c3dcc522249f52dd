"""What the HDF5 probes (probe_full_disk.py, probe_hdf5.py, probe_kill.py) share: the recording
they train on, the small BRNN training config, a subprocess runner and the h5py read-back."""

import os
import subprocess

SHARED = os.environ.get("DYNID_SHARED_DIR", os.path.join(os.path.dirname(__file__), "..", "..",
                                                         "shared"))
RECORDING = "sin_XYZ_10s_T2_5_Tz_4T_r15_ang_vel_torq.csv"
# The [model] and [data] sections of every probe's training run; a probe appends its own
# [split] ... [training] sections. Placeholders: {data} (folder) and {file} (RECORDING).
TRAIN_TOML_HEAD = """[model]
kind = "brnn"
configuration = "nid"
units = [4]
[data]
dir = "{data}"
files = ["{file}"]
inputs = ["ang_left_*", "vel_left_*"]
outputs = ["torq_left_*"]
past = 2
future = 2
on_bad_row = "skip"
"""
# Reads every dataset of the HDF5 file argv[1] (h5py verifies the checksums): exit 0 iff complete.
READ_ALL = ("import h5py, sys; f = h5py.File(sys.argv[1], 'r'); "
            "f.visititems(lambda n, o: o[()] if isinstance(o, h5py.Dataset) else None)")


def recording_path():
    return os.path.join(SHARED, "datasets", "baxter", "train", RECORDING)


def train_toml(tail):
    """The training config for RECORDING: TRAIN_TOML_HEAD filled in, then `tail`."""
    recording = recording_path()
    return TRAIN_TOML_HEAD.format(data=os.path.dirname(recording), file=RECORDING) + tail


def checkpointing_toml(epochs):
    """train_toml with a checkpoint every epoch, on one thread (the write probes' training run)."""
    return train_toml(f"[training]\nepochs = {epochs}\ncheckpoint_every = 1\nthreads = 1\n")


def run(cmd, timeout=60):
    """(exit code, stdout, stderr) of cmd, output decoded with replacement."""
    p = subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout)
    return p.returncode, p.stdout, p.stderr
