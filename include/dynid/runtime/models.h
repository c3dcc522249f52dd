// dynid's header-only real-time runtime: runs an exported model (runtime/model_data.h) in a
// control loop. Depends on Eigen only (no tape, no HDF5, no file I/O); docs/export.md.
//
// Every model has the same interface:
//   Step(x, y)            pushes one sample of the model's input columns (physical units);
//                         once the window is full, writes the outputs (physical units) of the
//                         sample latency() samples back and returns true (false before);
//   Reset()               forgets the pushed samples;
//   PredictWindow(w, y)   one whole window, row-major (window() samples × num_inputs());
//   PredictBatch(w, n, y) n windows back to back, outputs row-major n × num_outputs().
// All memory is allocated by the constructor; Step, Reset, PredictWindow and PredictBatch
// allocate nothing, throw nothing and may run in a real-time thread. A model object is not
// thread-safe (it holds its scratch space): use one per thread.
//
// Sizes known at compile time (the code `dynid export --format cpp` writes) are template
// parameters of Brnn, so its kernels are fixed-size; kDynamic takes them from the data.
// The streaming state caches each sample's input projection W·x + b of the first recurrent
// layer, which every window containing the sample reuses.
#ifndef DYNID_RUNTIME_MODELS_H_
#define DYNID_RUNTIME_MODELS_H_

#include <Eigen/Core>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "dynid/core/error.h"
#include "dynid/runtime/model_data.h"

namespace dynid::runtime {

inline constexpr int kDynamic = Eigen::Dynamic;

// Cell tags for Brnn.
struct Gru {};
struct Lstm {};

namespace internal {

// A float array allocated once, by the constructor, zeroed, on a 64-byte boundary: the kernels
// load whole SIMD registers from it, and an AVX-512 load that straddles two cache lines costs
// two (a GEMV over a 16-byte-aligned matrix ran at half speed).
class Buffer {
 public:
  static constexpr std::align_val_t kAlignment{64};
  Buffer() = default;
  explicit Buffer(std::size_t n) : data_(Allocate(n)), size_(n) {}
  Buffer(Buffer&&) noexcept = default;
  Buffer& operator=(Buffer&&) noexcept = default;
  Buffer(const Buffer& o) : Buffer(o.size_) { std::copy(o.begin(), o.end(), begin()); }
  Buffer& operator=(const Buffer& o) {
    if (this != &o) *this = Buffer(o);
    return *this;
  }
  float* data() { return data_.get(); }
  const float* data() const { return data_.get(); }
  float* begin() { return data_.get(); }
  float* end() { return data_.get() + size_; }
  const float* begin() const { return data_.get(); }
  const float* end() const { return data_.get() + size_; }
  std::size_t size() const { return size_; }
  float& operator[](std::size_t i) { return data_.get()[i]; }
  float operator[](std::size_t i) const { return data_.get()[i]; }

 private:
  struct Free {
    void operator()(float* p) const noexcept { ::operator delete[](p, kAlignment); }
  };
  static float* Allocate(std::size_t n) {
    if (n == 0) return nullptr;
    auto* p = static_cast<float*>(::operator new[](n * sizeof(float), kAlignment));
    std::fill(p, p + n, 0.0f);
    return p;
  }
  std::unique_ptr<float, Free> data_;
  std::size_t size_ = 0;
};

inline Buffer ToFloat(const std::vector<double>& v) {
  Buffer b(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) b[i] = static_cast<float>(v[i]);
  return b;
}

// Rows [first, first + count) of a column-major matrix, as a contiguous column-major copy.
inline Buffer RowBlock(const Matrix& m, int first, int count) {
  Buffer b(static_cast<std::size_t>(count) * static_cast<std::size_t>(m.cols));
  for (int c = 0; c < m.cols; ++c) {
    for (int r = 0; r < count; ++r) {
      b[static_cast<std::size_t>(c) * count + r] = static_cast<float>(m(first + r, c));
    }
  }
  return b;
}

constexpr int Times(int k, int n) { return n == kDynamic ? kDynamic : k * n; }

// y += A x, A rows × cols column-major with leading dimension lda, on Eigen's SIMD packets
// (AVX2/FMA with -march=native here, SSE2 in a portable build): blocks of up to 8 packets of
// rows are accumulated in registers over all columns, so y is read and written once.
// (GCC warns that the SIMD types' alignment attributes are dropped in template arguments, as
// Eigen's own headers do; harmless here.)
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"
#endif
using Packet = Eigen::internal::packet_traits<float>::type;
inline constexpr int kPacket = Eigen::internal::packet_traits<float>::size;

// Below 8 packets of rows a single set of accumulators is bound by the FMA latency (each adds
// `cols` products in sequence), so the even and odd columns go to two sets, added at the end.
template <int Regs>
EIGEN_STRONG_INLINE void GemvBlock(const float* A, int lda, const float* x, float* y,
                                   int cols) noexcept {
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  constexpr int kSets = Regs >= 8 ? 1 : 2;
  Packet acc[kSets][Regs];
  for (int k = 0; k < Regs; ++k)
    acc[0][k] = ploadu<Packet>(y + static_cast<std::ptrdiff_t>(k) * kPacket);
  if constexpr (kSets == 2) {
    for (int k = 0; k < Regs; ++k) acc[1][k] = Eigen::internal::pset1<Packet>(0.0f);
  }
  int j = 0;
  for (; j + kSets <= cols; j += kSets) {
    for (int s = 0; s < kSets; ++s) {
      const Packet xj = Eigen::internal::pset1<Packet>(x[j + s]);
      const float* a = A + static_cast<std::ptrdiff_t>(j + s) * lda;
      for (int k = 0; k < Regs; ++k) {
        acc[s][k] =
            pmadd(ploadu<Packet>(a + static_cast<std::ptrdiff_t>(k) * kPacket), xj, acc[s][k]);
      }
    }
  }
  for (; j < cols; ++j) {
    const Packet xj = Eigen::internal::pset1<Packet>(x[j]);
    const float* a = A + static_cast<std::ptrdiff_t>(j) * lda;
    for (int k = 0; k < Regs; ++k)
      acc[0][k] =
          pmadd(ploadu<Packet>(a + static_cast<std::ptrdiff_t>(k) * kPacket), xj, acc[0][k]);
  }
  if constexpr (kSets == 2) {
    for (int k = 0; k < Regs; ++k) acc[0][k] = Eigen::internal::padd(acc[0][k], acc[1][k]);
  }
  for (int k = 0; k < Regs; ++k)
    Eigen::internal::pstoreu(y + static_cast<std::ptrdiff_t>(k) * kPacket, acc[0][k]);
}

// y += A x for fewer rows than a packet, with At = Aᵀ (row-major A, rows × cols): one dot
// product per row on packets along the columns (the column-major loop would be scalar).
EIGEN_STRONG_INLINE void GemvRowMajorAcc(const float* At, const float* x, float* y, int rows,
                                         int cols) noexcept {
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  const int vec = cols - cols % kPacket;
  for (int r = 0; r < rows; ++r) {
    const float* a = At + static_cast<std::ptrdiff_t>(r) * cols;
    Packet acc0 = Eigen::internal::pset1<Packet>(0.0f), acc1 = acc0;
    int j = 0;
    for (; j + 2 * kPacket <= vec; j += 2 * kPacket) {
      acc0 = pmadd(ploadu<Packet>(a + j), ploadu<Packet>(x + j), acc0);
      acc1 = pmadd(ploadu<Packet>(a + j + kPacket), ploadu<Packet>(x + j + kPacket), acc1);
    }
    if (j < vec) acc0 = pmadd(ploadu<Packet>(a + j), ploadu<Packet>(x + j), acc0);
    float sum = Eigen::internal::predux(Eigen::internal::padd(acc0, acc1));
    for (j = vec; j < cols; ++j) sum += a[j] * x[j];
    y[r] += sum;
  }
}

EIGEN_STRONG_INLINE void GemvAccLd(const float* A, int lda, const float* x, float* y, int rows,
                                   int cols) noexcept {
  int r = 0;
  for (; r + 8 * kPacket <= rows; r += 8 * kPacket) GemvBlock<8>(A + r, lda, x, y + r, cols);
  if (r + 4 * kPacket <= rows) {
    GemvBlock<4>(A + r, lda, x, y + r, cols);
    r += 4 * kPacket;
  }
  if (r + 2 * kPacket <= rows) {
    GemvBlock<2>(A + r, lda, x, y + r, cols);
    r += 2 * kPacket;
  }
  if (r + kPacket <= rows) {
    GemvBlock<1>(A + r, lda, x, y + r, cols);
    r += kPacket;
  }
  for (; r < rows; ++r) {
    float s = y[r];
    for (int j = 0; j < cols; ++j) s += A[static_cast<std::ptrdiff_t>(j) * lda + r] * x[j];
    y[r] = s;
  }
}

// y += A x with A rows × cols column-major (lda = rows); R, C fixed or kDynamic (fixed sizes
// become constants in the inlined loops).
template <int R, int C>
EIGEN_STRONG_INLINE void GemvAcc(const float* A, const float* x, float* y, int rows,
                                 int cols) noexcept {
  if constexpr (R != kDynamic) rows = R;
  if constexpr (C != kDynamic) cols = C;
  GemvAccLd(A, rows, x, y, rows, cols);
}

// Y += A X for a few columns: A rows × inner (lda), X inner × cols (ldx), Y rows × cols (ldy),
// all column-major. Each column's sums run in the same order as GemvAccLd's, so a column of
// the result equals the matrix-vector product bit for bit; A is read once for all columns.
template <int Regs, int Cols>
EIGEN_STRONG_INLINE void GemmBlock(const float* A, int lda, const float* X, int ldx, float* Y,
                                   int ldy, int inner) noexcept {
  using Eigen::internal::ploadu;
  using Eigen::internal::pmadd;
  Packet acc[Cols][Regs];
  for (int c = 0; c < Cols; ++c) {
    for (int k = 0; k < Regs; ++k)
      acc[c][k] = ploadu<Packet>(Y + static_cast<std::ptrdiff_t>(c) * ldy +
                                 static_cast<std::ptrdiff_t>(k) * kPacket);
  }
  for (int j = 0; j < inner; ++j) {
    const float* a = A + static_cast<std::ptrdiff_t>(j) * lda;
    Packet av[Regs];
    for (int k = 0; k < Regs; ++k)
      av[k] = ploadu<Packet>(a + static_cast<std::ptrdiff_t>(k) * kPacket);
    for (int c = 0; c < Cols; ++c) {
      const Packet x = Eigen::internal::pset1<Packet>(X[c * ldx + j]);
      for (int k = 0; k < Regs; ++k) acc[c][k] = pmadd(av[k], x, acc[c][k]);
    }
  }
  for (int c = 0; c < Cols; ++c) {
    for (int k = 0; k < Regs; ++k) {
      Eigen::internal::pstoreu(
          Y + static_cast<std::ptrdiff_t>(c) * ldy + static_cast<std::ptrdiff_t>(k) * kPacket,
          acc[c][k]);
    }
  }
}

template <int Cols>
EIGEN_STRONG_INLINE void GemmRows(const float* A, int lda, const float* X, int ldx, float* Y,
                                  int ldy, int rows, int inner) noexcept {
  int r = 0;
  for (; r + 2 * kPacket <= rows; r += 2 * kPacket) {
    GemmBlock<2, Cols>(A + r, lda, X, ldx, Y + r, ldy, inner);
  }
  if (r + kPacket <= rows) {
    GemmBlock<1, Cols>(A + r, lda, X, ldx, Y + r, ldy, inner);
    r += kPacket;
  }
  for (; r < rows; ++r) {
    for (int c = 0; c < Cols; ++c) {
      float s = Y[c * ldy + r];
      for (int j = 0; j < inner; ++j)
        s += A[static_cast<std::ptrdiff_t>(j) * lda + r] * X[c * ldx + j];
      Y[c * ldy + r] = s;
    }
  }
}

inline void GemmAcc(const float* A, int lda, const float* X, int ldx, float* Y, int ldy, int rows,
                    int inner, int cols) noexcept {
  for (int c0 = 0; c0 < cols; c0 += 5) {
    const float* x = X + static_cast<std::ptrdiff_t>(c0) * ldx;
    float* y = Y + static_cast<std::ptrdiff_t>(c0) * ldy;
    switch (std::min(5, cols - c0)) {
      case 1:
        GemmRows<1>(A, lda, x, ldx, y, ldy, rows, inner);
        break;
      case 2:
        GemmRows<2>(A, lda, x, ldx, y, ldy, rows, inner);
        break;
      case 3:
        GemmRows<3>(A, lda, x, ldx, y, ldy, rows, inner);
        break;
      case 4:
        GemmRows<4>(A, lda, x, ldx, y, ldy, rows, inner);
        break;
      default:
        GemmRows<5>(A, lda, x, ldx, y, ldy, rows, inner);
        break;
    }
  }
}
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

// The engine's element-wise functions (ad/ops.cpp): Eigen's vectorised tanh, and the logistic
// through it, σ(x) = ½ tanh(x/2) + ½.
// (Eigen::Map writes through y; the check does not look into the dependent Map type.)
template <int N>
inline void TanhInPlace(float* y, int n) noexcept {  // NOLINT(readability-non-const-parameter)
  Eigen::Map<Eigen::Array<float, N, 1>> v(y, n);
  v = v.tanh();
}
template <int N>
inline void SigmoidInPlace(float* y, int n) noexcept {  // NOLINT(readability-non-const-parameter)
  Eigen::Map<Eigen::Array<float, N, 1>> v(y, n);
  v = 0.5f * (0.5f * v).tanh() + 0.5f;
}

inline void Activate(float* y, int n, Activation a, float slope) noexcept {
  Eigen::Map<Eigen::ArrayXf> v(y, n);
  switch (a) {
    case Activation::kTanh:
      v = v.tanh();
      break;
    case Activation::kSigmoid:
      v = 0.5f * (0.5f * v).tanh() + 0.5f;
      break;
    case Activation::kRelu:
      v = v.max(0.0f);
      break;
    case Activation::kLeakyRelu:
      // The engine's (v > 0).select(v, slope v), without a branch per element.
      v = v.max(0.0f) + slope * v.min(0.0f);
      break;
    case Activation::kLinear:
      break;
  }
}

// A row-major copy of a column-major matrix.
inline Buffer Transposed(const Matrix& m) {
  Buffer b(static_cast<std::size_t>(m.rows) * static_cast<std::size_t>(m.cols));
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      b[static_cast<std::size_t>(r) * static_cast<std::size_t>(m.cols) + c] =
          static_cast<float>(m(r, c));
    }
  }
  return b;
}

// y = f(W x + b). Fewer outputs than a packet from at least a packet of inputs (a torque head)
// take the row-major dot products.
template <int Out = kDynamic, int In = kDynamic>
struct DenseKernel {
  Buffer W, b;
  int in = 0, out = 0;
  bool row_major = false;
  Activation activation = Activation::kLinear;
  float slope = 0.01f;

  DenseKernel() = default;
  explicit DenseKernel(const Layer& l)
      : W(RowMajor(l) ? Transposed(l.W) : RowBlock(l.W, 0, l.units)),
        b(ToFloat(l.b.data)),
        in(l.inputs),
        out(l.units),
        row_major(RowMajor(l)),
        activation(l.activation),
        slope(static_cast<float>(l.leaky_slope)) {}
  static bool RowMajor(const Layer& l) { return l.units < kPacket && l.inputs >= kPacket; }
  void Apply(const float* x, float* y) const noexcept {
    std::copy(b.begin(), b.end(), y);
    if (row_major) {
      GemvRowMajorAcc(W.data(), x, y, out, in);
    } else {
      GemvAcc<Out, In>(W.data(), x, y, out, in);
    }
    Activate(y, out, activation, slope);
  }
};

// One GRU or LSTM layer: the input projection p = W x + b of a sample, and one recurrent step
// on it. Gate layouts of ad/recurrent.h; `first` means the state before the step is zero, so
// the recurrent products vanish (as the engine skips them).
template <class Tag, int In, int N>
struct CellKernel;

template <int In, int N>
struct CellKernel<Gru, In, N> {
  static constexpr int kGates = 3;
  Buffer W, Uzr, Uh, b;
  int in = 0, n = 0;

  CellKernel() = default;
  explicit CellKernel(const Layer& l)
      : W(RowBlock(l.W, 0, 3 * l.units)),
        Uzr(RowBlock(l.U, 0, 2 * l.units)),
        Uh(RowBlock(l.U, 2 * l.units, l.units)),
        b(ToFloat(l.b.data)),
        in(l.inputs),
        n(l.units) {}
  int state_size() const { return n; }
  int proj_size() const { return 3 * n; }
  int scratch_size() const { return 4 * n; }
  void Project(const float* x, float* p) const noexcept {
    std::copy(b.begin(), b.end(), p);
    GemvAcc<Times(3, N), In>(W.data(), x, p, 3 * n, in);
  }
  // h: n, updated in place; g: scratch_size().
  void Step(const float* p, float* h, float* g, bool first) const noexcept {
    float* z = g;
    float* hc = g + std::ptrdiff_t{2} * n;
    float* rx = g + std::ptrdiff_t{3} * n;
    if (first) {
      std::copy(p, p + n, z);
      std::copy(p + std::ptrdiff_t{2} * n, p + std::ptrdiff_t{3} * n, hc);
      SigmoidInPlace<N>(z, n);
      TanhInPlace<N>(hc, n);
      for (int i = 0; i < n; ++i) h[i] = hc[i] + z[i] * (0.0f - hc[i]);
      return;
    }
    std::copy(p, p + std::ptrdiff_t{3} * n, g);
    GemvAcc<Times(2, N), N>(Uzr.data(), h, g, 2 * n, n);
    SigmoidInPlace<Times(2, N)>(g, 2 * n);
    const float* r = g + n;
    for (int i = 0; i < n; ++i) rx[i] = r[i] * h[i];
    GemvAcc<N, N>(Uh.data(), rx, hc, n, n);
    TanhInPlace<N>(hc, n);
    for (int i = 0; i < n; ++i) h[i] = hc[i] + z[i] * (h[i] - hc[i]);
  }
  // Step() for C states side by side (H: n × C) that all read the same sample's projection p;
  // g: scratch of 4n·C. Equal to C calls of Step, with U read once.
  void StepColumns(const float* p, float* H, int C, float* g) const noexcept {
    float* zr = g;                              // 2n × C
    float* hc = g + std::ptrdiff_t{2} * n * C;  // n × C
    float* rx = g + std::ptrdiff_t{3} * n * C;  // n × C
    for (int c = 0; c < C; ++c) {
      std::copy(p, p + std::ptrdiff_t{2} * n, zr + std::ptrdiff_t{2} * n * c);
      std::copy(p + std::ptrdiff_t{2} * n, p + std::ptrdiff_t{3} * n,
                hc + static_cast<std::ptrdiff_t>(n) * c);
    }
    GemmAcc(Uzr.data(), 2 * n, H, n, zr, 2 * n, 2 * n, n, C);
    SigmoidInPlace<kDynamic>(zr, 2 * n * C);
    for (int c = 0; c < C; ++c) {
      for (int i = 0; i < n; ++i) rx[n * c + i] = zr[2 * n * c + n + i] * H[n * c + i];
    }
    GemmAcc(Uh.data(), n, rx, n, hc, n, n, n, C);
    TanhInPlace<kDynamic>(hc, n * C);
    for (int c = 0; c < C; ++c) {
      const float* z = zr + std::ptrdiff_t{2} * n * c;
      float* h = H + static_cast<std::ptrdiff_t>(n) * c;
      const float* t = hc + static_cast<std::ptrdiff_t>(n) * c;
      for (int i = 0; i < n; ++i) h[i] = t[i] + z[i] * (h[i] - t[i]);
    }
  }
};

template <int In, int N>
struct CellKernel<Lstm, In, N> {
  static constexpr int kGates = 4;
  Buffer W, U, b;
  int in = 0, n = 0;

  CellKernel() = default;
  explicit CellKernel(const Layer& l)
      : W(RowBlock(l.W, 0, 4 * l.units)),
        U(RowBlock(l.U, 0, 4 * l.units)),
        b(ToFloat(l.b.data)),
        in(l.inputs),
        n(l.units) {}
  int state_size() const { return 2 * n; }  // [h; c]
  int proj_size() const { return 4 * n; }
  int scratch_size() const { return 4 * n; }
  void Project(const float* x, float* p) const noexcept {
    std::copy(b.begin(), b.end(), p);
    GemvAcc<Times(4, N), In>(W.data(), x, p, 4 * n, in);
  }
  // s = [h; c] (2n), updated in place; a: scratch_size().
  void Step(const float* p, float* s, float* a, bool first) const noexcept {
    float* h = s;
    float* c = s + n;
    std::copy(p, p + std::ptrdiff_t{4} * n, a);
    if (!first) GemvAcc<Times(4, N), N>(U.data(), h, a, 4 * n, n);
    SigmoidInPlace<Times(2, N)>(a, 2 * n);
    TanhInPlace<N>(a + std::ptrdiff_t{2} * n, n);
    SigmoidInPlace<N>(a + std::ptrdiff_t{3} * n, n);
    const float* i_gate = a;
    const float* f_gate = a + n;
    const float* g_gate = a + std::ptrdiff_t{2} * n;
    const float* o_gate = a + std::ptrdiff_t{3} * n;
    for (int k = 0; k < n; ++k) c[k] = f_gate[k] * (first ? 0.0f : c[k]) + i_gate[k] * g_gate[k];
    float* tc = a;  // i is no longer needed
    std::copy(c, c + n, tc);
    TanhInPlace<N>(tc, n);
    for (int k = 0; k < n; ++k) h[k] = o_gate[k] * tc[k];
  }
};

// A second thread for one job at a time, spinning between jobs so that a post costs no system
// call. Post() offers the job and returns; Finish() (before the next post, or before anything
// that reads the job's results) waits for the helper or, if the helper has not picked the job
// up (it was asleep, or descheduled), runs the job itself: nothing waits on a wake-up. After
// spin_ns without a job the helper sleeps (std::atomic::wait) until a post wakes it.
class Helper {
 public:
  using Job = void (*)(void*);
  Helper(Job job, void* context, std::int64_t spin_ns)
      : job_(job), context_(context), spin_ns_(spin_ns), thread_([this] { Loop(); }) {}
  Helper(const Helper&) = delete;
  Helper& operator=(const Helper&) = delete;
  ~Helper() {
    stop_.store(true, std::memory_order_release);
    state_.store(kPosted, std::memory_order_release);
    state_.notify_one();
    thread_.join();
  }
  void Post() noexcept {
    state_.store(kPosted, std::memory_order_release);
    if (sleeping_.load(std::memory_order_acquire)) state_.notify_one();
  }
  void Finish() noexcept {
    if (state_.load(std::memory_order_acquire) == kIdle) return;  // nothing posted
    int expected = kPosted;
    if (state_.compare_exchange_strong(expected, kIdle, std::memory_order_acq_rel)) {
      job_(context_);  // taken back: the helper never started it
      return;
    }
    while (state_.load(std::memory_order_acquire) != kDone) Pause();
    state_.store(kIdle, std::memory_order_release);
  }

 private:
  static constexpr int kIdle = 0, kPosted = 1, kRunning = 2, kDone = 3;
  static void Pause() noexcept {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  void Loop() noexcept {
    using Clock = std::chrono::steady_clock;
    auto last = Clock::now();
    for (;;) {
      int expected = kPosted;
      if (state_.compare_exchange_weak(expected, kRunning, std::memory_order_acq_rel)) {
        if (stop_.load(std::memory_order_acquire)) return;
        job_(context_);
        state_.store(kDone, std::memory_order_release);
        last = Clock::now();
        continue;
      }
      if (stop_.load(std::memory_order_acquire)) return;
      Pause();
      if (Clock::now() - last > std::chrono::nanoseconds(spin_ns_)) {
        sleeping_.store(true, std::memory_order_release);
        state_.wait(kIdle, std::memory_order_acquire);  // returns at once unless still idle
        sleeping_.store(false, std::memory_order_release);
        last = Clock::now();
      }
    }
  }

  Job job_;
  void* context_;
  std::int64_t spin_ns_;
  std::atomic<int> state_{kIdle};
  std::atomic<bool> sleeping_{false}, stop_{false};
  std::thread thread_;
};

// ---- networks: what a window computes, given its normalised samples ---------------------
// Each has proj_size() (floats cached per sample by the stream), Project(x, p) for one
// normalised sample, and Eval(window, proj, y) with window = window() samples × num_inputs
// (sample-major), proj = window() × proj_size() and y the normalised outputs.

template <class Tag, int NIn, int NOut, int N>
class BrnnNet {
 public:
  explicit BrnnNet(const ModelData& d)
      : fwd_(d.layers[0]),
        bwd_(d.layers[1]),
        out_(d.layers[2]),
        past_(d.past),
        window_(d.window()),
        future_(d.future),
        h_(static_cast<std::size_t>(2 * fwd_.state_size())),
        hb_(static_cast<std::size_t>(bwd_.state_size())),
        g_(static_cast<std::size_t>(fwd_.scratch_size())),
        chains_(static_cast<std::size_t>(fwd_.n) * static_cast<std::size_t>(std::max(past_, 1))),
        done_(static_cast<std::size_t>(fwd_.n) * static_cast<std::size_t>(future_ + 1)),
        gs_(static_cast<std::size_t>(4 * fwd_.n) * static_cast<std::size_t>(std::max(past_, 1))),
        gf_(static_cast<std::size_t>(fwd_.scratch_size())) {
    if ((NIn != kDynamic && NIn != d.num_inputs) || (NOut != kDynamic && NOut != d.num_outputs) ||
        (N != kDynamic && N != d.layers[0].units)) {
      throw Error(std::string(NameOf(d.kind)) +
                  ": the model's sizes differ from the runtime type's template sizes");
    }
  }
  int proj_size() const { return fwd_.proj_size() + bwd_.proj_size(); }
  void Project(const float* x, float* p) const noexcept {
    fwd_.Project(x, p);
    bwd_.Project(x, p + fwd_.proj_size());
  }
  void Eval(const float* /*window*/, const float* proj, float* y) noexcept {
    const int ps = proj_size();
    const int n = fwd_.n;
    float* hf = h_.data();  // state of the forward cell ([h; c] for LSTM)
    float* hb = hb_.data();
    std::fill(hf, hf + fwd_.state_size(), 0.0f);
    std::fill(hb, hb + bwd_.state_size(), 0.0f);
    for (int s = 0; s <= past_; ++s)
      fwd_.Step(proj + static_cast<std::ptrdiff_t>(s) * ps, hf, g_.data(), s == 0);
    const float* pb = proj + fwd_.proj_size();
    for (int s = window_ - 1; s >= past_; --s) {
      bwd_.Step(pb + static_cast<std::ptrdiff_t>(s) * ps, hb, g_.data(), s == window_ - 1);
    }
    // [h_fwd; h_bwd]: h of each state sits in its first n entries.
    // (For LSTM this overwrites c_fwd, no longer needed.)
    std::copy(hb, hb + n, hf + n);
    out_.Apply(hf, y);
  }

  // Streaming (GRU cells): the forward chains of the next `past` windows advance together
  // as each sample arrives, since they all read it (U_fwd is read once per sample instead of
  // once per chain); a chain is complete `future` samples before its window's output.
  static constexpr bool kStreams = std::is_same_v<Tag, Gru>;
  void StreamReset() noexcept {
    StreamFinish();
    std::fill(chains_.begin(), chains_.end(), 0.0f);
    std::fill(done_.begin(), done_.end(), 0.0f);
    column_ = slot_ = 0;
  }
  // p: the projections of the sample just pushed. With a helper thread (SetThreads(2)) the
  // forward chains advance there while StreamEval runs the backward chain here and Step
  // returns: the output of this sample's window reads the forward state completed `future`
  // samples ago, not this push's (so future = 0 keeps one thread), and the next push or Reset
  // first joins the job (StreamFinish; PredictWindow shares only the weights with it). The
  // projection ring's slot the job reads is not written again before that.
  void StreamPush(const float* p) noexcept {
    StreamFinish();  // the previous push's job (long done, normally: a whole step ago)
    job_p_ = p;
    job_slot_ = slot_;
    job_column_ = column_;
    if (past_ > 0) column_ = column_ + 1 == past_ ? 0 : column_ + 1;
    slot_ = slot_ == future_ ? 0 : slot_ + 1;
    if (helper_.p != nullptr) {
      helper_.p->Post();
    } else {
      ForwardJob(this);
    }
  }
  void StreamFinish() noexcept {
    if (helper_.p != nullptr) helper_.p->Finish();
  }
  // threads: 1 (default) or 2 (a helper thread that spins spin_ns between steps, then sleeps).
  // Not on the hot path: it starts or stops the thread. Returns false if 2 cannot help (no
  // future samples) and keeps one thread.
  bool SetThreads(int threads, std::int64_t spin_ns) {
    StreamFinish();
    helper_.p.reset();
    if (threads < 2 || future_ == 0 || !kStreams) return threads < 2;
    helper_.p = std::make_unique<Helper>(&BrnnNet::ForwardJob, this, spin_ns);
    return true;
  }
  // After StreamPush of the window's newest sample.
  void StreamEval(const float* proj, float* y) noexcept {
    const int ps = proj_size();
    const int n = fwd_.n;
    float* hb = hb_.data();
    std::fill(hb, hb + n, 0.0f);
    const float* pb = proj + fwd_.proj_size();
    for (int s = window_ - 1; s >= past_; --s) {
      bwd_.Step(pb + static_cast<std::ptrdiff_t>(s) * ps, hb, g_.data(), s == window_ - 1);
    }
    if (future_ == 0) StreamFinish();  // the output reads this push's chain
    float* hf = h_.data();
    const float* done = done_.data() + static_cast<std::ptrdiff_t>(slot_) * n;
    std::copy(done, done + n, hf);
    std::copy(hb, hb + n, hf + n);
    out_.Apply(hf, y);
  }

 private:
  // The forward half of StreamPush, on the state the push recorded (job_*): run by the helper
  // thread or inline. It touches only chains_, done_[job_slot_] and gf_, gs_.
  static void ForwardJob(void* self) noexcept {
    if constexpr (kStreams) ForwardChains(static_cast<BrnnNet*>(self));
  }
  static void ForwardChains(BrnnNet* net) noexcept {
    const int n = net->fwd_.n;
    float* done = net->done_.data() + static_cast<std::ptrdiff_t>(net->job_slot_) * n;
    if (net->past_ > 0) {
      net->fwd_.StepColumns(net->job_p_, net->chains_.data(), net->past_, net->gs_.data());
      float* oldest = net->chains_.data() + static_cast<std::ptrdiff_t>(net->job_column_) * n;
      std::copy(oldest, oldest + n, done);  // it has read samples a .. a + past
      net->fwd_.Step(net->job_p_, oldest, net->gf_.data(), true);  // the window starting here
    } else {
      net->fwd_.Step(net->job_p_, done, net->gf_.data(), true);
    }
  }

  CellKernel<Tag, NIn, N> fwd_, bwd_;
  DenseKernel<NOut, Times(2, N)> out_;
  int past_, window_, future_;
  Buffer h_, hb_, g_;
  Buffer chains_;  // n × past: forward states of the windows in flight
  Buffer done_;    // (future + 1) × n: completed forward states, by window
  Buffer gs_;      // scratch of StepColumns
  Buffer gf_;      // scratch of the forward job's Step (g_ is the backward chain's)
  int column_ = 0, slot_ = 0;
  const float* job_p_ = nullptr;
  int job_slot_ = 0, job_column_ = 0;
  // SetThreads(2). A copied or moved-to model starts on one thread (the helper's job points
  // at this object); declared last, so it joins before the buffers go.
  struct HelperSlot {
    std::unique_ptr<Helper> p;
    HelperSlot() = default;
    HelperSlot(const HelperSlot& /*other*/) {}
    HelperSlot(HelperSlot&& /*other*/) noexcept {}
    // Self-assignment keeps the helper: its job still points at this object.
    HelperSlot& operator=(const HelperSlot& other) {
      if (this != &other) p.reset();
      return *this;
    }
    HelperSlot& operator=(HelperSlot&& /*other*/) noexcept {
      p.reset();
      return *this;
    }
  } helper_;
};

// Stacked GRU (kind gru: samples 0..past) or LSTM (kind lstm: the whole window) layers, the
// last layer's final h, then dense layers.
template <class Tag>
class StackNet {
 public:
  explicit StackNet(const ModelData& d) : window_(d.window()) {
    const LayerType cell = std::is_same_v<Tag, Gru> ? LayerType::kGru : LayerType::kLstm;
    steps_ = cell == LayerType::kGru ? d.past + 1 : d.window();
    std::size_t i = 0;
    int widest = 1, scratch = 1;
    for (; i < d.layers.size() && d.layers[i].type == cell; ++i) {
      cells_.emplace_back(d.layers[i]);
      widest = std::max({widest, cells_.back().state_size(), cells_.back().proj_size()});
      scratch = std::max(scratch, cells_.back().scratch_size());
    }
    for (; i < d.layers.size(); ++i) {
      dense_.emplace_back(d.layers[i]);
      widest = std::max(widest, d.layers[i].units);
    }
    const auto seq = static_cast<std::size_t>(steps_) * static_cast<std::size_t>(widest);
    seq_a_ = Buffer{seq};
    seq_b_ = Buffer{seq};
    state_ = Buffer(static_cast<std::size_t>(widest));
    proj_ = Buffer(static_cast<std::size_t>(widest));
    g_ = Buffer(static_cast<std::size_t>(scratch));
    dense_a_ = Buffer(static_cast<std::size_t>(widest));
    dense_b_ = Buffer(static_cast<std::size_t>(widest));
  }
  int proj_size() const { return cells_.front().proj_size(); }
  void Project(const float* x, float* p) const noexcept { cells_.front().Project(x, p); }
  void Eval(const float* /*window*/, const float* proj, float* y) noexcept {
    const int ps = proj_size();
    const float* below = nullptr;  // outputs (h) of the layer below, steps × its n
    int below_n = 0;
    float* outs[2] = {seq_a_.data(), seq_b_.data()};
    for (std::size_t l = 0; l < cells_.size(); ++l) {
      const auto& cell = cells_[l];
      float* s = state_.data();
      std::fill(s, s + cell.state_size(), 0.0f);
      float* out = outs[l % 2];
      const bool last = l + 1 == cells_.size();
      for (int t = 0; t < steps_; ++t) {
        const float* p = proj + static_cast<std::ptrdiff_t>(t) * ps;
        if (l > 0) {
          cell.Project(below + static_cast<std::ptrdiff_t>(t) * below_n, proj_.data());
          p = proj_.data();
        }
        cell.Step(p, s, g_.data(), t == 0);
        if (!last) std::copy(s, s + cell.n, out + t * cell.n);
      }
      below = out;
      below_n = cell.n;
    }
    const float* h = state_.data();
    float* bufs[2] = {dense_a_.data(), dense_b_.data()};
    for (std::size_t k = 0; k < dense_.size(); ++k) {
      float* o = k + 1 == dense_.size() ? y : bufs[k % 2];
      dense_[k].Apply(h, o);
      h = o;
    }
  }

 private:
  std::vector<CellKernel<Tag, kDynamic, kDynamic>> cells_;
  std::vector<DenseKernel<>> dense_;
  int window_ = 0, steps_ = 0;
  Buffer seq_a_, seq_b_, state_, proj_, g_, dense_a_, dense_b_;
};

// Dense layers on the flattened window (mlp, relu).
class MlpNet {
 public:
  explicit MlpNet(const ModelData& d) {
    int widest = 1;
    for (const Layer& l : d.layers) {
      dense_.emplace_back(l);
      widest = std::max(widest, l.units);
    }
    a_ = Buffer(static_cast<std::size_t>(widest));
    b_ = Buffer(static_cast<std::size_t>(widest));
  }
  static int proj_size() { return 0; }
  void Project(const float* /*x*/, float* /*p*/) const noexcept {}
  void Eval(const float* window, const float* /*proj*/, float* y) noexcept {
    const float* h = window;
    float* bufs[2] = {a_.data(), b_.data()};
    for (std::size_t k = 0; k < dense_.size(); ++k) {
      float* o = k + 1 == dense_.size() ? y : bufs[k % 2];
      dense_[k].Apply(h, o);
      h = o;
    }
  }

 private:
  std::vector<DenseKernel<>> dense_;
  Buffer a_, b_;
};

// ols: y = W x + b on the flattened window; poly: on its features [x, x_i x_j (i <= j)].
// In double, as the engine fits and evaluates them: least-squares weights of correlated
// features cancel each other, and float weights or sums lose digits the output needs.
class LinearNet {
 public:
  explicit LinearNet(const ModelData& d)
      : poly_(d.layers[0].type == LayerType::kPoly),
        n_(d.layers[0].inputs),
        features_(poly_ ? NumPolynomialFeatures(n_) : n_),
        out_(d.layers[0].units),
        Wt_(Transposed(d.layers[0].W)),
        b_(d.layers[0].b.data),
        f_(static_cast<std::size_t>(features_)) {}
  static int proj_size() { return 0; }
  void Project(const float* /*x*/, float* /*p*/) const noexcept {}
  void Eval(const float* window, const float* /*proj*/, float* y) noexcept {
    double* f = f_.data();
    for (int i = 0; i < n_; ++i) f[i] = window[i];
    if (poly_) {
      double* q = f + n_;
      for (int i = 0; i < n_; ++i) {
        for (int j = i; j < n_; ++j) *q++ = f[i] * f[j];
      }
    }
    // A few outputs: one vectorised dot product each over the rows of W (kept transposed).
    const Eigen::Map<const Eigen::VectorXd> fv(f, features_);
    for (int r = 0; r < out_; ++r) {
      const Eigen::Map<const Eigen::VectorXd> w(
          Wt_.data() + static_cast<std::ptrdiff_t>(r) * features_, features_);
      y[r] = static_cast<float>(b_[static_cast<std::size_t>(r)] + w.dot(fv));
    }
  }

 private:
  static std::vector<double> Transposed(const Matrix& m) {
    std::vector<double> t(m.data.size());
    for (int r = 0; r < m.rows; ++r) {
      for (int c = 0; c < m.cols; ++c) {
        t[static_cast<std::size_t>(r) * static_cast<std::size_t>(m.cols) +
          static_cast<std::size_t>(c)] = m(r, c);
      }
    }
    return t;
  }

  bool poly_ = false;
  int n_ = 0, features_ = 0, out_ = 0;
  std::vector<double> Wt_, b_, f_;
};

}  // namespace internal

// A network with its normalisation and the streaming state of a control loop.
template <class Net>
class StreamingModel {
 public:
  explicit StreamingModel(const ModelData& d) : StreamingModel(d, Checked(d)) {}

  int num_inputs() const { return n_in_; }
  int num_outputs() const { return n_out_; }
  int window() const { return window_; }
  int latency() const { return latency_; }
  void Reset() noexcept {
    head_ = filled_ = 0;
    if constexpr (Streams()) net_.StreamReset();
  }
  // BRNN with GRU cells: threads = 2 runs the forward direction's chains on a helper thread
  // while Step runs the backward chain (the two directions are independent), for control loops
  // that can spare the second core. The helper spins spin_ns after each step (so the next post
  // costs no system call), then sleeps; a step that finds it asleep does the work itself.
  // Starts or stops a thread: call it before the loop, not in it. Returns whether the model
  // takes the setting (false: other kinds, or a window without future samples, stay on one).
  bool SetThreads(int threads, std::int64_t spin_ns = 2'000'000) {
    if constexpr (requires { net_.SetThreads(threads, spin_ns); }) {
      return net_.SetThreads(threads, spin_ns);
    } else {
      return threads < 2;
    }
  }

  bool Step(const float* x, float* y) noexcept {
    const int slot = head_;
    float* xs = ring_.data() + static_cast<std::ptrdiff_t>(slot) * n_in_;
    Normalise(x, xs);
    std::copy(xs, xs + n_in_, xs + static_cast<std::ptrdiff_t>(window_) * n_in_);
    if (ps_ > 0) {
      float* p = proj_.data() + static_cast<std::ptrdiff_t>(slot) * ps_;
      net_.Project(xs, p);
      std::copy(p, p + ps_, p + static_cast<std::ptrdiff_t>(window_) * ps_);
      if constexpr (Streams()) net_.StreamPush(p);
    }
    if (!rbd_.empty()) {
      float* r = rbd_ring_.data() + static_cast<std::ptrdiff_t>(slot) * n_out_;
      for (int j = 0; j < n_out_; ++j) r[j] = x[rbd_[static_cast<std::size_t>(j)]];
      std::copy(r, r + n_out_, r + static_cast<std::ptrdiff_t>(window_) * n_out_);
    }
    head_ = slot + 1 == window_ ? 0 : slot + 1;
    if (filled_ < window_) ++filled_;
    if (filled_ < window_) return false;
    // The window (oldest first) starts at the slot after the newest sample's.
    const auto start = static_cast<std::ptrdiff_t>(head_);
    if constexpr (Streams()) {
      net_.StreamEval(proj_.data() + start * ps_, yn_.data());
    } else {
      net_.Eval(ring_.data() + start * n_in_, proj_.data() + start * ps_, yn_.data());
    }
    const float* rbd = rbd_.empty() ? nullptr : rbd_ring_.data() + (start + target_) * n_out_;
    Finish(rbd, y, 1);
    return true;
  }

  void PredictWindow(const float* window, float* y) noexcept {
    for (int s = 0; s < window_; ++s) {
      float* xs = win_.data() + static_cast<std::ptrdiff_t>(s) * n_in_;
      Normalise(window + static_cast<std::ptrdiff_t>(s) * n_in_, xs);
      if (ps_ > 0) net_.Project(xs, win_proj_.data() + static_cast<std::ptrdiff_t>(s) * ps_);
    }
    net_.Eval(win_.data(), win_proj_.data(), yn_.data());
    Finish(window + static_cast<std::ptrdiff_t>(target_) * n_in_, y, 0);
  }

  void PredictBatch(const float* windows, int count, float* y) noexcept {
    const std::ptrdiff_t in = static_cast<std::ptrdiff_t>(window_) * n_in_;
    for (int b = 0; b < count; ++b)
      PredictWindow(windows + b * in, y + static_cast<std::ptrdiff_t>(b) * n_out_);
  }

 private:
  static const ModelData& Checked(const ModelData& d) {
    std::string error;
    if (!d.IsValid(&error)) throw Error("runtime model: " + error);
    return d;
  }
  StreamingModel(const ModelData& d, const ModelData& /*checked*/)
      : net_(d),
        n_in_(d.num_inputs),
        n_out_(d.num_outputs),
        window_(d.window()),
        latency_(d.latency()),
        target_(d.target_index()),
        ps_(net_.proj_size()),
        offset_(Offsets(d.input_scaling, n_in_)),
        inv_scale_(Inverse(Scales(d.input_scaling, n_in_))),
        out_offset_(Offsets(d.output_scaling, n_out_)),
        out_scale_(Scales(d.output_scaling, n_out_)),
        rbd_(d.rbd_inputs),
        ring_(Size(2 * window_, n_in_)),
        proj_(Size(2 * window_, ps_)),
        rbd_ring_(Size(2 * window_, rbd_.empty() ? 0 : n_out_)),
        win_(Size(window_, n_in_)),
        win_proj_(Size(window_, ps_)),
        yn_(Size(1, n_out_)) {}

  static std::size_t Size(int a, int b) {
    return static_cast<std::size_t>(a) * static_cast<std::size_t>(b);
  }
  static std::vector<double> Offsets(const Scaling& s, int n) {
    return s.kind == ScalingKind::kNone ? std::vector<double>(static_cast<std::size_t>(n), 0.0)
                                        : s.offset;
  }
  static std::vector<double> Inverse(std::vector<double> v) {
    for (double& x : v) x = 1.0 / x;
    return v;
  }
  static std::vector<double> Scales(const Scaling& s, int n) {
    return s.kind == ScalingKind::kNone ? std::vector<double>(static_cast<std::size_t>(n), 1.0)
                                        : s.scale;
  }
  // In double, then rounded, as the engine normalises its data (by the reciprocal: a division
  // per input costs more than the whole OLS model).
  void Normalise(const float* x, float* xs) const noexcept {
    for (int j = 0; j < n_in_; ++j) {
      const auto k = static_cast<std::size_t>(j);
      xs[j] = static_cast<float>((static_cast<double>(x[j]) - offset_[k]) * inv_scale_[k]);
    }
  }
  // rbd: τ_RBD of the target sample, at stride 1 (the stream's ring) or, with `raw_window`
  // set, the target sample's raw input row.
  void Finish(const float* rbd, float* y, int ring) const noexcept {
    for (int j = 0; j < n_out_; ++j) {
      const auto k = static_cast<std::size_t>(j);
      double v = out_offset_[k] + out_scale_[k] * static_cast<double>(yn_[j]);
      if (!rbd_.empty()) v += ring != 0 ? rbd[j] : rbd[rbd_[k]];
      y[j] = static_cast<float>(v);
    }
  }

  Net net_;
  int n_in_, n_out_, window_, latency_, target_, ps_;
  std::vector<double> offset_, inv_scale_, out_offset_, out_scale_;
  std::vector<int> rbd_;
  internal::Buffer ring_, proj_, rbd_ring_, win_, win_proj_, yn_;
  int head_ = 0;    // slot of the next sample
  int filled_ = 0;  // samples held, up to the window

  static constexpr bool Streams() {
    if constexpr (requires { Net::kStreams; }) {
      return Net::kStreams;
    } else {
      return false;
    }
  }
};

// brnn (Gru) and brnn_lstm (Lstm); fixed sizes make the kernels fixed-size.
template <class Cell, int NIn = kDynamic, int NOut = kDynamic, int Units = kDynamic>
using Brnn = StreamingModel<internal::BrnnNet<Cell, NIn, NOut, Units>>;
using GruStack = StreamingModel<internal::StackNet<Gru>>;    // kind gru
using LstmStack = StreamingModel<internal::StackNet<Lstm>>;  // kind lstm
using Mlp = StreamingModel<internal::MlpNet>;                // mlp, relu
using Linear = StreamingModel<internal::LinearNet>;          // ols, poly

// Any kind, chosen from the data at construction (sizes from the data).
class AnyModel {
 public:
  explicit AnyModel(const ModelData& d) : model_(Make(d)) {}
  int num_inputs() const {
    return std::visit([](const auto& m) { return m.num_inputs(); }, model_);
  }
  int num_outputs() const {
    return std::visit([](const auto& m) { return m.num_outputs(); }, model_);
  }
  int window() const {
    return std::visit([](const auto& m) { return m.window(); }, model_);
  }
  int latency() const {
    return std::visit([](const auto& m) { return m.latency(); }, model_);
  }
  void Reset() noexcept {
    Dispatch(model_, [](auto& m) { m.Reset(); });
  }
  bool Step(const float* x, float* y) noexcept {
    return Dispatch(model_, [&](auto& m) { return m.Step(x, y); });
  }
  void PredictWindow(const float* window, float* y) noexcept {
    Dispatch(model_, [&](auto& m) { m.PredictWindow(window, y); });
  }
  void PredictBatch(const float* windows, int count, float* y) noexcept {
    Dispatch(model_, [&](auto& m) { m.PredictBatch(windows, count, y); });
  }
  // StreamingModel::SetThreads.
  bool SetThreads(int threads, std::int64_t spin_ns = 2'000'000) {
    return std::visit([&](auto& m) { return m.SetThreads(threads, spin_ns); }, model_);
  }

 private:
  using Variant = std::variant<Brnn<Gru>, Brnn<Lstm>, GruStack, LstmStack, Mlp, Linear>;
  static Variant Make(const ModelData& d) {
    switch (d.kind) {
      case ModelKind::kBrnn:
        return Variant(std::in_place_type<Brnn<Gru>>, d);
      case ModelKind::kBrnnLstm:
        return Variant(std::in_place_type<Brnn<Lstm>>, d);
      case ModelKind::kGru:
        return Variant(std::in_place_type<GruStack>, d);
      case ModelKind::kLstm:
        return Variant(std::in_place_type<LstmStack>, d);
      case ModelKind::kMlp:
      case ModelKind::kRelu:
        return Variant(std::in_place_type<Mlp>, d);
      case ModelKind::kOls:
      case ModelKind::kPoly:
        return Variant(std::in_place_type<Linear>, d);
    }
    throw Error("runtime model: unknown kind " + std::to_string(static_cast<int>(d.kind)));
  }
  // The inference calls dispatch on the index rather than through std::visit, which throws
  // std::bad_variant_access on a valueless variant: they stay noexcept without a throw inside.
  // Valueless (only after an assignment from another model that ran out of memory) ends the
  // program, as std::visit's exception through noexcept did.
  template <class F>
  using DispatchResult = std::invoke_result_t<const F&, std::variant_alternative_t<0, Variant>&>;
  template <std::size_t I = 0, class F>
  static DispatchResult<F> Dispatch(Variant& v, const F& f) noexcept {
    if constexpr (I + 1 < std::variant_size_v<Variant>) {
      if (v.index() != I) return Dispatch<I + 1>(v, f);
    }
    auto* model = std::get_if<I>(&v);
    if (model == nullptr) std::terminate();
    return f(*model);
  }
  Variant model_;
};

}  // namespace dynid::runtime

#endif  // DYNID_RUNTIME_MODELS_H_
