// Time to load the 12 Baxter training files (about 22 MB of text, 67,858 rows × 21 columns)
// with ReadDataset: parse, pooled dt estimate. Run:
//   build/ci/benchmarks/dynid_data_load_benchmark
#include <benchmark/benchmark.h>

#include <string>

#include "dynid/data/reader.h"
#include "dynid/data/text_io.h"

namespace {

const std::string kBaxter = std::string(DYNID_SHARED_DIR) + "/datasets/baxter/train";

void BM_LoadBaxterTrain(benchmark::State& state) {
  dynid::data::ReadOptions options;
  options.on_bad_row = dynid::data::OnBadRow::kSkip;  // one file ends with a truncated row
  options.threads = static_cast<int>(state.range(0));
  std::int64_t rows = 0;
  for (auto _ : state) {
    dynid::data::ReadSummary summary;
    dynid::data::Dataset d = dynid::data::ReadDataset({kBaxter}, options, &summary);
    rows = summary.rows;
    benchmark::DoNotOptimize(d.trajectories.data());
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.SetItemsProcessed(state.iterations() * rows);
}
BENCHMARK(BM_LoadBaxterTrain)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ParseOneBaxterFile(benchmark::State& state) {
  const std::string path = kBaxter + "/Random_ang_vel_torq.csv";
  for (auto _ : state) {
    dynid::data::Trajectory t = dynid::data::ReadTextFile(path, {}, nullptr);
    benchmark::DoNotOptimize(t.values.data());
  }
}
BENCHMARK(BM_ParseOneBaxterFile)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
