// The replacement operator delete below frees what the replacement operator new malloc'ed; GCC 12
// cannot see the pairing when it inlines library deallocations and warns wrongly.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

#include "dynid/optim/adam.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "dynid/core/error.h"

// Counts every global operator new in this test program, so a test can assert that Adam::Step
// allocates nothing.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace dynid::optim {
namespace {

// Reference values from PyTorch 1.13.0a0 (Debian /usr/bin/python3), 5 steps on the quadratic
// f(w) = ½ wᵀAw − bᵀw, gradient Aw − b, lr 0.1, betas (0.9, 0.999), eps 1e-8:
//
//   import torch
//   A = [[3.0, 0.5, -0.2], [0.5, 2.0, 0.3], [-0.2, 0.3, 1.0]]; bvec = [1.0, -2.0, 0.5]
//   w0 = [0.3, -0.7, 1.2]
//   for dtype in (torch.float32, torch.float64):
//     for name, cls, wd in (("adam", torch.optim.Adam, 0.0), ("adam_l2", torch.optim.Adam, 0.1),
//                           ("adamw", torch.optim.AdamW, 0.1)):
//       Am = torch.tensor(A, dtype=dtype); bv = torch.tensor(bvec, dtype=dtype)
//       w = torch.tensor(w0, dtype=dtype, requires_grad=True)
//       opt = cls([w], lr=0.1, betas=(0.9, 0.999), eps=1e-8, weight_decay=wd)
//       for step in range(5):
//         opt.zero_grad(); w.grad = Am @ w.detach() - bv; opt.step()
//       st = opt.state[w]; print(dtype, name, w, st["exp_avg"], st["exp_avg_sq"])
struct TorchReference {
  WeightDecayType type;
  double weight_decay;
  double w[3], m[3], v[3];
};

const TorchReference kTorchFloat[] = {
    {WeightDecayType::kL2,
     0.0,
     {0.6853456497192383, -1.1812360286712646, 0.7938740253448486},
     {-0.060872748494148254, 0.29224494099617004, 0.048011455684900284},
     {0.0007311484660021961, 0.0031333419028669596, 0.0002934234798885882}},
    {WeightDecayType::kL2,
     0.1,
     {0.6654231548309326, -1.176021933555603, 0.7619563341140747},
     {-0.044222839176654816, 0.2539975643157959, 0.08694383502006531},
     {0.0006715279305353761, 0.002532237907871604, 0.00051686423830688}},
    {WeightDecayType::kDecoupled,
     0.1,
     {0.6668551564216614, -1.1392735242843628, 0.756061315536499},
     {-0.06545773893594742, 0.30205512046813965, 0.04175819456577301},
     {0.0007253571529872715, 0.003256417578086257, 0.00029040445224381983}},
};

const TorchReference kTorchDouble[] = {
    {WeightDecayType::kL2,
     0.0,
     {0.6853456355399138, -1.1812359854295877, 0.7938739728235845},
     {-0.060872771302082074, 0.2922449146836953, 0.048011434456973014},
     {0.0007311486002437702, 0.0031333410889948826, 0.00029342338554202106}},
    {WeightDecayType::kL2,
     0.1,
     {0.6654231597639876, -1.1760219110731207, 0.7619562908797363},
     {-0.04422287824206411, 0.2539975979059248, 0.08694383623111016},
     {0.0006715279182056349, 0.002532237789983406, 0.0005168640778211858}},
    {WeightDecayType::kDecoupled,
     0.1,
     {0.6668551057478788, -1.1392734898565866, 0.7560612116975255},
     {-0.06545776414020459, 0.3020551207223976, 0.04175817879131622},
     {0.0007253569894833103, 0.0032564169692347856, 0.00029040437699267093}},
};

// The quadratic's gradient, summed in the order torch's 3x3 matvec uses for such a small case.
template <typename Scalar>
void QuadraticGradient(const Scalar* w, Scalar* g) {
  const Scalar A[3][3] = {{Scalar(3.0), Scalar(0.5), Scalar(-0.2)},
                          {Scalar(0.5), Scalar(2.0), Scalar(0.3)},
                          {Scalar(-0.2), Scalar(0.3), Scalar(1.0)}};
  const Scalar b[3] = {Scalar(1.0), Scalar(-2.0), Scalar(0.5)};
  for (int i = 0; i < 3; ++i) {
    Scalar s = 0;
    for (int j = 0; j < 3; ++j) s += A[i][j] * w[j];
    g[i] = s - b[i];
  }
}

template <typename Scalar>
void CheckAgainstTorch(const TorchReference& ref, double tolerance) {
  AdamOptions options;
  options.learning_rate = 0.1;
  options.weight_decay = ref.weight_decay;
  options.weight_decay_type = ref.type;
  // Two blocks (w[0..1] and w[2]) to exercise the block offsets.
  std::vector<Scalar> w = {Scalar(0.3), Scalar(-0.7), Scalar(1.2)}, g(3);
  Adam<Scalar> adam(options);
  adam.AddParameterBlock(w.data(), g.data(), 2);
  adam.AddParameterBlock(std::span<Scalar>(w.data() + 2, 1), std::span<const Scalar>(&g[2], 1));
  for (int step = 0; step < 5; ++step) {
    QuadraticGradient(w.data(), g.data());
    adam.Step();
  }
  const AdamState<Scalar> state = adam.GetState();
  EXPECT_EQ(state.step, 5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(w[i], ref.w[i], tolerance * std::fabs(ref.w[i])) << "w" << i;
    EXPECT_NEAR(state.first_moment[i], ref.m[i], tolerance * std::fabs(ref.m[i])) << "m" << i;
    EXPECT_NEAR(state.second_moment[i], ref.v[i], tolerance * std::fabs(ref.v[i])) << "v" << i;
  }
}

TEST(AdamTest, MatchesTorchInFloat) {
  for (const TorchReference& ref : kTorchFloat) {
    SCOPED_TRACE(WeightDecayTypeToString(ref.type) + std::string(" ") +
                 std::to_string(ref.weight_decay));
    CheckAgainstTorch<float>(ref, 1e-6);
  }
}

TEST(AdamTest, MatchesTorchInDouble) {
  for (const TorchReference& ref : kTorchDouble) {
    SCOPED_TRACE(WeightDecayTypeToString(ref.type) + std::string(" ") +
                 std::to_string(ref.weight_decay));
    CheckAgainstTorch<double>(ref, 1e-12);
  }
}

// Bias correction: at t = 1, m̂ = g and v̂ = g², so every weight moves by lr·g/(|g| + ε) ≈ lr.
TEST(AdamTest, FirstStepIsLearningRateTimesSign) {
  AdamOptions options;
  options.learning_rate = 0.01;
  std::vector<double> w = {1.0, 2.0, 3.0}, g = {1e-3, -5.0, 200.0};
  Adam<double> adam(options);
  adam.AddParameterBlock(w, g);
  adam.Step();
  EXPECT_NEAR(w[0], 1.0 - 0.01 * 1e-3 / (1e-3 + 1e-8), 1e-15);
  EXPECT_NEAR(w[1], 2.0 + 0.01 * 5.0 / (5.0 + 1e-8), 1e-15);
  EXPECT_NEAR(w[2], 3.0 - 0.01 * 200.0 / (200.0 + 1e-8), 1e-15);
}

TEST(AdamTest, StepDoesNotAllocate) {
  std::vector<float> a(1000, 1.0f), ga(1000, 0.5f), b(7, -1.0f), gb(7, 2.0f);
  Adam<float> adam(AdamOptions{});
  const long at_start = g_allocations.load();
  adam.AddParameterBlock(a, ga);
  adam.AddParameterBlock(b, gb);
  EXPECT_GT(g_allocations.load() - at_start, 0);  // the counter sees registration's buffers
  adam.Step();
  const long before = g_allocations.load();
  for (int i = 0; i < 10; ++i) adam.Step();
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(adam.step_count(), 11);
  EXPECT_EQ(adam.NumParameters(), 1007);
  EXPECT_EQ(adam.NumParameterBlocks(), 2);
}

// With a worker thread the blocks are updated in two halves on two threads: the weights and
// moments are bitwise those of one thread (the BRNN's block sizes, every weight-decay mode).
TEST(AdamTest, WorkerSplitIsBitwiseOneThread) {
  const std::vector<size_t> sizes = {2688, 12288, 192, 2688, 12288, 192, 896, 7};
  ad::ParallelWorker worker;
  for (WeightDecayType type : {WeightDecayType::kL2, WeightDecayType::kDecoupled}) {
    for (double decay : {0.0, 1e-2}) {
      AdamOptions options;
      options.weight_decay = decay;
      options.weight_decay_type = type;
      std::mt19937 rng(3);
      std::normal_distribution<float> normal;
      std::vector<std::vector<float>> w1, g, w2;
      for (size_t n : sizes) {
        std::vector<float> w(n);
        for (float& x : w) x = normal(rng);
        w1.push_back(w);
        w2.push_back(w);
        g.emplace_back(n);
      }
      Adam<float> one(options), two(options);
      for (size_t b = 0; b < sizes.size(); ++b) {
        one.AddParameterBlock(w1[b], g[b]);
        two.AddParameterBlock(w2[b], g[b]);
      }
      for (int step = 0; step < 5; ++step) {
        for (auto& block : g) {
          for (float& x : block) x = normal(rng);
        }
        one.Step();
        two.Step(&worker);
      }
      EXPECT_EQ(w1, w2) << "decay " << decay;
      EXPECT_EQ(one.GetState().first_moment, two.GetState().first_moment);
      EXPECT_EQ(one.GetState().second_moment, two.GetState().second_moment);
    }
  }
}

// A checkpoint taken after 3 steps and restored into a fresh optimiser continues exactly as the
// uninterrupted run.
TEST(AdamTest, StateRoundTripResumesExactly) {
  AdamOptions options;
  options.learning_rate = 0.05;
  options.weight_decay = 0.01;
  options.weight_decay_type = WeightDecayType::kDecoupled;
  std::vector<double> w1 = {0.3, -0.7, 1.2}, g1(3);
  Adam<double> run(options);
  run.AddParameterBlock(w1, g1);
  for (int k = 0; k < 3; ++k) {
    QuadraticGradient(w1.data(), g1.data());
    run.Step();
  }
  const AdamState<double> checkpoint = run.GetState();
  std::vector<double> w2 = w1, g2(3);
  for (int k = 0; k < 4; ++k) {
    QuadraticGradient(w1.data(), g1.data());
    run.Step();
  }
  Adam<double> resumed(options);
  resumed.AddParameterBlock(w2, g2);
  resumed.SetState(checkpoint);
  EXPECT_EQ(resumed.step_count(), 3);
  for (int k = 0; k < 4; ++k) {
    QuadraticGradient(w2.data(), g2.data());
    resumed.Step();
  }
  for (int i = 0; i < 3; ++i) EXPECT_EQ(w1[i], w2[i]);

  resumed.Reset();
  EXPECT_EQ(resumed.step_count(), 0);
  for (double m : resumed.GetState().first_moment) EXPECT_EQ(m, 0.0);
}

// One spelling per type, the configuration's (optimizer.l2_mode), each read back to its type;
// "l2", optim's old spelling of kL2, stays an alias.
TEST(AdamTest, EnumStrings) {
  EXPECT_STREQ(WeightDecayTypeToString(WeightDecayType::kL2), "loss");
  EXPECT_STREQ(WeightDecayTypeToString(WeightDecayType::kDecoupled), "decoupled");
  for (WeightDecayType type : kWeightDecayTypes) {
    WeightDecayType t =
        type == WeightDecayType::kL2 ? WeightDecayType::kDecoupled : WeightDecayType::kL2;
    EXPECT_TRUE(StringToWeightDecayType(WeightDecayTypeToString(type), &t));
    EXPECT_EQ(t, type);
  }
  WeightDecayType t = WeightDecayType::kDecoupled;
  EXPECT_TRUE(StringToWeightDecayType("l2", &t));
  EXPECT_EQ(t, WeightDecayType::kL2);
  EXPECT_FALSE(StringToWeightDecayType("adamw", &t));
  EXPECT_EQ(t, WeightDecayType::kL2);
}

TEST(AdamTest, InvalidOptionsMessages) {
  struct Case {
    void (*set)(AdamOptions*);
    const char* message;
  };
  const Case cases[] = {
      {[](AdamOptions* o) { o->learning_rate = 0; }, "learning_rate must be > 0, got 0"},
      {[](AdamOptions* o) { o->beta1 = 1; }, "beta1 must be in [0, 1), got 1"},
      {[](AdamOptions* o) { o->beta2 = -0.1; }, "beta2 must be in [0, 1), got -0.1"},
      {[](AdamOptions* o) { o->epsilon = 0; }, "epsilon must be > 0, got 0"},
      {[](AdamOptions* o) { o->weight_decay = -1; }, "weight_decay must be >= 0, got -1"},
      {[](AdamOptions* o) {
         o->learning_rate = 0.5;
         o->weight_decay = 2;
         o->weight_decay_type = WeightDecayType::kDecoupled;
       },
       "learning_rate * weight_decay must be < 1 for decoupled weight decay, got 1"},
  };
  for (const Case& c : cases) {
    AdamOptions options;
    c.set(&options);
    std::string error;
    EXPECT_FALSE(options.IsValid(&error));
    EXPECT_EQ(error, c.message);
    try {
      Adam<float> adam(options);
      ADD_FAILURE() << "expected an error for " << c.message;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()), std::string("Adam options: ") + c.message);
    }
  }
  EXPECT_TRUE(AdamOptions().IsValid(nullptr));
}

TEST(AdamTest, BadBlocksAndStateMessages) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::vector<double> w(3), g(2), g3(3);
  Adam<double> adam(AdamOptions{});
  EXPECT_EQ(message([&] { adam.AddParameterBlock(w, g); }),
            "Adam: parameter block 0 has 3 values but 2 gradient entries");
  EXPECT_EQ(message([&] { adam.AddParameterBlock(std::span<double>(), g); }),
            "Adam: parameter block 0 is empty or null");
  adam.AddParameterBlock(w, g3);
  EXPECT_EQ(message([&] {
              adam.SetState({1, {0.0, 0.0}, {0.0, 0.0, 0.0}});
            }),
            "Adam state: moments have 2 and 3 entries but the optimiser has 3 parameters");
  EXPECT_EQ(message([&] {
              adam.SetState({-1, {0, 0, 0}, {0, 0, 0}});
            }),
            "Adam state: step must be >= 0, got -1");
  EXPECT_EQ(message([&] { adam.set_learning_rate(-1); }),
            "Adam: learning_rate must be > 0, got -1");
  adam.Step();
  EXPECT_EQ(message([&] { adam.AddParameterBlock(w, g3); }),
            "Adam: parameter block 1 added after step 1; register every block before the first "
            "step");
  adam.set_learning_rate(0.5);
  EXPECT_EQ(adam.options().learning_rate, 0.5);
}

}  // namespace
}  // namespace dynid::optim
