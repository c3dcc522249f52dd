// The header-only runtime alone, built by benchmarks/compare_runtime_peers.sh without -march
// (any x86-64: SSE2; names BM_RuntimePortable...) and with -march=x86-64-v3 (AVX2 + FMA, no
// AVX-512; -DDYNID_BENCH_FLAVOUR=\"Avx2\", names BM_RuntimeAvx2...) from nothing but its
// headers, Eigen and nlohmann-json: single-step latency of the models that
// runtime_benchmark.cpp exported as JSON (DYNID_RUNTIME_JSON_DIR).
//
//   c++ -std=c++20 -O3 -DNDEBUG -Iinclude -isystem /usr/include/eigen3
//       benchmarks/runtime_portable_bench.cpp -lbenchmark -lpthread -o runtime_portable_bench
//   ./runtime_portable_bench <json dir>
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "dynid/runtime/json.h"
#include "dynid/runtime/models.h"

#ifndef DYNID_BENCH_FLAVOUR
#define DYNID_BENCH_FLAVOUR "Portable"
#endif

namespace {

template <typename Model>
void Steps(benchmark::State& state, Model& model) {
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.0f, 1.0f);
  const int n_in = model.num_inputs();
  std::vector<float> x(static_cast<size_t>(1024 * n_in)),
      y(static_cast<size_t>(model.num_outputs()));
  for (float& v : x) v = g(rng);
  for (int i = 0; i < 2 * model.window(); ++i) model.Step(x.data() + i * n_in, y.data());
  long k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(model.Step(x.data() + (k++ % 1024) * n_in, y.data()));
    benchmark::ClobberMemory();
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <folder of exported JSON models>\n", argv[0]);
    return 2;
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(argv[1])) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    const dynid::runtime::ModelData d = dynid::runtime::ReadModelJson(f);
    const std::string name = f.stem().string();
    const std::string prefix = std::string("BM_Runtime") + DYNID_BENCH_FLAVOUR;
    benchmark::RegisterBenchmark((prefix + "/" + name).c_str(), [d](benchmark::State& s) {
      dynid::runtime::AnyModel m(d);
      Steps(s, m);
    });
    if (d.kind == dynid::runtime::ModelKind::kBrnn && d.num_inputs == 14 && d.num_outputs == 7 &&
        d.layers[0].units == 64) {
      benchmark::RegisterBenchmark((prefix + "Fixed/" + name).c_str(), [d](benchmark::State& s) {
        dynid::runtime::Brnn<dynid::runtime::Gru, 14, 7, 64> m(d);
        Steps(s, m);
      });
      benchmark::RegisterBenchmark((prefix + "Fixed2Threads/" + name).c_str(),
                                   [d](benchmark::State& s) {
                                     dynid::runtime::Brnn<dynid::runtime::Gru, 14, 7, 64> m(d);
                                     if (!m.SetThreads(2)) s.SkipWithError("SetThreads(2)");
                                     Steps(s, m);
                                   });
    }
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
