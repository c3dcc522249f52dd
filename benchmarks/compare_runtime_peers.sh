#!/usr/bin/env bash
# Runs the single-step latency benchmark of every model kind (engine, header-only runtime,
# exported C) and its PyTorch peer one after the other on this machine, and prints one table
# with the ratios. Usage: benchmarks/compare_runtime_peers.sh [build dir, default build/release]
# Needs DYNID_WITH_PEER=1 scripts/install-deps.sh (python3-torch) and a built benchmark.
set -euo pipefail
source "$(dirname "$0")/peer_common.sh" dynid_runtime_benchmark "$@"
json=$(mktemp)
peer=$(mktemp)
models=$(mktemp -d)
portable=$(mktemp)
avx2=$(mktemp)
trap 'rm -rf "$json" "$peer" "$models" "$portable" "$portable.bin" "$avx2" "$avx2.bin"' EXIT
DYNID_RUNTIME_JSON_DIR="$models" "$bench" --benchmark_out="$json" --benchmark_out_format=json \
  --benchmark_min_time=0.5
# The header-only runtime built without -march (portable x86-64), on the same models.
c++ -std=c++20 -O3 -DNDEBUG -Iinclude -isystem /usr/include/eigen3 \
  benchmarks/runtime_portable_bench.cpp -lbenchmark -lpthread -o "$portable.bin"
"$portable.bin" "$models" --benchmark_out="$portable" --benchmark_out_format=json \
  --benchmark_min_time=0.5
# And for AVX2 + FMA without AVX-512 (x86-64-v3: the portable build of a Haswell-or-newer fleet).
c++ -std=c++20 -O3 -DNDEBUG -march=x86-64-v3 -DDYNID_BENCH_FLAVOUR='"Avx2"' -Iinclude \
  -isystem /usr/include/eigen3 benchmarks/runtime_portable_bench.cpp -lbenchmark -lpthread \
  -o "$avx2.bin"
"$avx2.bin" "$models" --benchmark_out="$avx2" --benchmark_out_format=json \
  --benchmark_min_time=0.5
/usr/bin/python3 benchmarks/runtime_peer_torch.py | tee "$peer"
/usr/bin/python3 - "$json" "$peer" "$portable" "$avx2" <<'PY'
import json, sys
runs = sum((json.load(open(sys.argv[i]))["benchmarks"] for i in (1, 3, 4)), [])
ns = {}
for r in runs:
    if "/" not in r["name"]:
        continue
    kind, model = r["name"].split("/")[:2]
    scale = {"ns": 1, "us": 1e3, "ms": 1e6}[r["time_unit"]]
    ns[(kind, model)] = r["real_time"] * scale
peer = {}
for line in open(sys.argv[2]):
    if not line.startswith("#"):
        name, t = line.split()
        peer[name] = float(t)
models = sorted({m for _, m in ns}, key=lambda m: list(peer).index(m) if m in peer else 99)
models = [m for m in models if ("BM_Engine", m) in ns]
nan = float("nan")
print(f"{'model':<22}{'engine':>10}{'runtime':>10}{'rt 2 thr':>10}{'rt AVX2':>10}{'AVX2 2thr':>10}"
      f"{'rt port.':>10}{'C -O2':>10}{'C native':>10}{'PyTorch':>10}{'engine/rt':>11}"
      f"{'torch/rt':>10}   (ns per step, real time)")
for m in models:
    fixed = ("BM_RuntimeFixed", m) in ns
    sfx = "Fixed" if fixed else ""
    rt = ns[("BM_Runtime" + sfx, m)]
    r2 = ns.get(("BM_RuntimeFixed2Threads", m), nan)
    ra = ns.get(("BM_RuntimeAvx2" + sfx, m), nan)
    ra2 = ns.get(("BM_RuntimeAvx2Fixed2Threads", m), nan)
    rp = ns.get(("BM_RuntimePortable" + sfx, m), nan)
    e, c, cn, p = ns[("BM_Engine", m)], ns[("BM_C", m)], ns[("BM_CNative", m)], peer.get(m, nan)
    best = min(rt, r2) if r2 == r2 else rt
    print(f"{m:<22}{e:>10.1f}{rt:>10.1f}{r2:>10.1f}{ra:>10.1f}{ra2:>10.1f}{rp:>10.1f}{c:>10.1f}"
          f"{cn:>10.1f}{p:>10.1f}{e / best:>10.1f}x{p / best:>9.1f}x")
peak = [r for r in runs if r["name"] == "BM_PeakFma"]
if peak:
    print(f"machine peak: {peak[0]['GMAC/s']:.1f} GMAC/s float (BM_PeakFma)")
PY
