// The Baxter BRNN training step on the ad engine (algorithms.md section 9): batch 32,
// 14 inputs, 64 GRU units per direction; an 11-sample window, the forward GRU reads
// samples 0..5 (start..t), the backward GRU samples 10..5 (end..t); final states
// concatenated (128) -> dense 7 -> MSE; float. One iteration = Tape::Reset + forward +
// backward + reading and zeroing the parameter gradients (no optimizer step), the same
// work benchmarks/brnn_peer_torch.py times for PyTorch. Items = windows.
//
//   build/ci/benchmarks/dynid_ad_brnn_benchmark
#include <benchmark/benchmark.h>

#include "dynid/ad/ops.h"
#include "dynid/ad/recurrent.h"
#include "dynid/ad/tape.h"

namespace {

using dynid::ad::GruSequenceArgs;
using dynid::ad::ParallelWorker;
using dynid::ad::Parameter;
using dynid::ad::Tape;
using dynid::ad::Var;

constexpr int kInputs = 14, kUnits = 64, kSteps = 6, kWindow = 11, kOutputs = 7;

struct Brnn {
  explicit Brnn(int batch)
      : B(batch),
        Wf(Random(3 * kUnits, kInputs)),
        Uf(Random(3 * kUnits, kUnits)),
        bf(Random(3 * kUnits, 1)),
        Wb(Random(3 * kUnits, kInputs)),
        Ub(Random(3 * kUnits, kUnits)),
        bb(Random(3 * kUnits, 1)),
        Wd(Random(kOutputs, 2 * kUnits)),
        bd(Random(kOutputs, 1)),
        // The window as kWindow time blocks of B columns: columns [k B, (k+1) B) = sample k.
        window(Eigen::MatrixXf::Random(kInputs, kWindow * B)),
        h0(Eigen::MatrixXf::Zero(kUnits, B)),
        target(Eigen::MatrixXf::Random(kOutputs, B)) {}

  static Eigen::MatrixXf Random(int r, int c) { return Eigen::MatrixXf::Random(r, c) * 0.2f; }

  // Returns the prediction (7 x B); samples 0..5 forward, 10..5 backward.
  Var<float> Forward(Tape<float>& tape, ParallelWorker* worker) {
    const Var<float> zero = tape.ConstantView(h0.data(), kUnits, B);
    const Var<float> past = tape.ConstantView(window.data(), kInputs, kSteps * B);
    const Var<float> future =
        tape.ConstantView(window.data() + static_cast<std::ptrdiff_t>(kWindow - kSteps) * B * kInputs,
                          kInputs, kSteps * B);
    GruSequenceArgs<float> fwd{past, zero, tape.Param(Wf), tape.Param(Uf), tape.Param(bf),
                               kSteps, false};
    GruSequenceArgs<float> bwd{future, zero, tape.Param(Wb), tape.Param(Ub), tape.Param(bb),
                               kSteps, true};
    const Var<float> h = dynid::ad::GruSequencePair(fwd, bwd, worker);  // 128 x B
    return dynid::ad::Add(dynid::ad::MatMul(tape.Param(Wd), h), tape.Param(bd));
  }

  float TrainStep(Tape<float>& tape, ParallelWorker* worker) {
    tape.Reset();
    const Var<float> loss =
        dynid::ad::MseLoss(Forward(tape, worker), tape.ConstantView(target.data(), kOutputs, B));
    tape.Backward(loss);
    const float g = Wf.grad()(0, 0) + Wb.grad()(0, 0);  // read the parameter gradients
    for (Parameter<float>* p : {&Wf, &Uf, &bf, &Wb, &Ub, &bb, &Wd, &bd}) p->ZeroGrad();
    return loss.value()(0, 0) + g;
  }

  int B;
  Parameter<float> Wf, Uf, bf, Wb, Ub, bb, Wd, bd;
  Eigen::MatrixXf window, h0, target;
};

void BM_BrnnTrainStep(benchmark::State& state) {
  const bool two_threads = state.range(0) == 2;
  Brnn net(32);
  Tape<float> tape;
  ParallelWorker worker;
  ParallelWorker* w = two_threads ? &worker : nullptr;
  for (auto _ : state) benchmark::DoNotOptimize(net.TrainStep(tape, w));
  state.SetItemsProcessed(state.iterations() * net.B);
  state.SetLabel(two_threads ? "2 threads (directions in parallel)" : "1 thread");
}
// Real (wall) time, as the PyTorch peer measures with perf_counter.
BENCHMARK(BM_BrnnTrainStep)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

// Single-window inference (batch 1, no-grad), one thread.
void BM_BrnnInference(benchmark::State& state) {
  Brnn net(1);
  Tape<float> tape;
  dynid::ad::NoGradGuard no_grad;
  for (auto _ : state) {
    tape.Reset();
    benchmark::DoNotOptimize(net.Forward(tape, nullptr).value()(0, 0));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_BrnnInference)->Unit(benchmark::kMicrosecond)->MinTime(2.0)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
