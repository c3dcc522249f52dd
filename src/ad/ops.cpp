// Each op's forward is followed by its backward. Backward functions only ADD into input
// gradients (several consumers of one value sum their contributions) and skip inputs that
// want no gradient (input_grad() == nullptr).
#include "dynid/ad/ops.h"

#include <cmath>
#include <string>

#include "ad/tape_internal.h"
#include "dynid/core/error.h"

namespace dynid::ad {

namespace {

using internal::Node;
using internal::Operand;
using internal::OpTape;

template <typename Scalar>
std::string ShapeOf(const Var<Scalar>& v) {
  return std::to_string(v.rows()) + "x" + std::to_string(v.cols());
}

template <typename Scalar>
void CheckSameTape(const char* op, const Var<Scalar>& a, const Var<Scalar>& b) {
  if (!a.valid() || !b.valid()) throw Error(std::string("ad: ") + op + ": empty Var");
  if (a.tape() != b.tape()) throw Error(std::string("ad: ") + op + ": inputs on different tapes");
}

template <typename Scalar>
[[noreturn]] void ThrowShapes(const char* op, const Var<Scalar>& a, const Var<Scalar>& b) {
  throw Error(std::string("ad: ") + op + ": incompatible shapes " + ShapeOf(a) + " and " +
              ShapeOf(b));
}

template <typename Scalar>
MatrixMap<Scalar> GradMap(const Node<Scalar>& n) {
  return MatrixMap<Scalar>(n.grad, n.rows, n.cols);
}

template <typename Scalar>
MatrixMap<Scalar> InputGradMap(const OpTape<Scalar>& t, const Node<Scalar>& n, int i) {
  const Operand<Scalar>& op = t.operand(n, i);
  return MatrixMap<Scalar>(t.input_grad(n, i), op.rows, op.cols);
}

// ---- MatMul -----------------------------------------------------------------------------

// C = A B: dA += G B^T, dB += A^T G.
template <typename Scalar>
void MatMulBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0).noalias() += g * t.operand(n, 1).map().transpose();
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1).noalias() += t.operand(n, 0).map().transpose() * g;
}

// C = A^T B: dA += B G^T, dB += A G.
template <typename Scalar>
void MatMulTNBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0).noalias() += t.operand(n, 1).map() * g.transpose();
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1).noalias() += t.operand(n, 0).map() * g;
}

// C = A B^T: dA += G B, dB += G^T A.
template <typename Scalar>
void MatMulNTBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0).noalias() += g * t.operand(n, 1).map();
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1).noalias() += g.transpose() * t.operand(n, 0).map();
}

// ---- Add / Sub --------------------------------------------------------------------------

enum Broadcast { kSameShape = 0, kRow = 1, kColumn = 2 };

template <typename Scalar>
Broadcast BroadcastOf(const char* op, const Var<Scalar>& a, const Var<Scalar>& b) {
  if (a.rows() == b.rows() && a.cols() == b.cols()) return kSameShape;
  if (b.rows() == 1 && b.cols() == a.cols()) return kRow;
  if (b.cols() == 1 && b.rows() == a.rows()) return kColumn;
  ThrowShapes(op, a, b);
}

// iarg[0] = broadcast kind, alpha = sign of b (+1 add, -1 subtract).
template <typename Scalar>
void AddBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0) += g;
  if (t.input_grad(n, 1)) {
    auto gb = InputGradMap(t, n, 1);
    switch (n.iarg[0]) {
      case kSameShape:
        gb += n.alpha * g;
        break;
      case kRow:
        gb += n.alpha * g.colwise().sum();
        break;
      default:
        gb += n.alpha * g.rowwise().sum();
        break;
    }
  }
}

template <typename Scalar>
Var<Scalar> AddOrSub(const char* op, const Var<Scalar>& a, const Var<Scalar>& b, Scalar sign) {
  CheckSameTape(op, a, b);
  const Broadcast kind = BroadcastOf(op, a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), a.cols());
  auto y = out.mutable_value();
  // The broadcasts add or subtract b's row or column itself: `sign * b.col(0)` would be
  // evaluated into a heap temporary by Eigen's Replicate (a malloc per Dense bias add).
  // a + (-1)·b and a - b are the same in IEEE arithmetic.
  switch (kind) {
    case kSameShape:
      y = a.value() + sign * b.value();
      break;
    case kRow:
      if (sign > 0) {
        y = a.value().rowwise() + b.value().row(0);
      } else {
        y = a.value().rowwise() - b.value().row(0);
      }
      break;
    default:
      if (sign > 0) {
        y = a.value().colwise() + b.value().col(0);
      } else {
        y = a.value().colwise() - b.value().col(0);
      }
      break;
  }
  if (t.ShouldRecord({a, b})) {
    Node<Scalar>* node = t.Record(op, &AddBackward<Scalar>, &out, {a, b});
    node->iarg[0] = kind;
    node->alpha = sign;
  }
  return out;
}

// ---- Mul / Scale ------------------------------------------------------------------------

template <typename Scalar>
void MulBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n).array();
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0).array() += g * t.operand(n, 1).map().array();
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1).array() += g * t.operand(n, 0).map().array();
}

template <typename Scalar>
void ScaleBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  InputGradMap(t, n, 0) += n.alpha * GradMap(n);
}

// ---- element-wise -----------------------------------------------------------------------

enum Unary { kSigmoid, kTanh, kRelu, kLeakyRelu, kExp, kLog, kSquare, kAbs };

template <typename Scalar>
void UnaryBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n).array();
  const auto x = t.operand(n, 0).map().array();
  const auto y = ConstMatrixMap<Scalar>(n.value, n.rows, n.cols).array();
  auto dx = InputGradMap(t, n, 0).array();
  const Scalar one(1), zero(0);
  switch (n.iarg[0]) {
    case kSigmoid:
      dx += g * y * (one - y);
      break;
    case kTanh:
      dx += g * (one - y.square());
      break;
    case kRelu:
      dx += (x > zero).select(g, zero);
      break;
    case kLeakyRelu:
      dx += (x > zero).select(g, n.alpha * g);
      break;
    case kExp:
      dx += g * y;
      break;
    case kLog:
      dx += g / x;
      break;
    case kSquare:
      dx += static_cast<Scalar>(2) * g * x;
      break;
    default:
      dx += g * x.sign();
      break;
  }
}

template <typename Scalar>
Var<Scalar> UnaryOp(const char* op, Unary kind, const Var<Scalar>& a, Scalar alpha = 0) {
  if (!a.valid()) throw Error(std::string("ad: ") + op + ": empty Var");
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), a.cols());
  auto y = out.mutable_value().array();
  const auto x = a.value().array();
  const Scalar half(0.5), zero(0);
  switch (kind) {
    // Logistic through Eigen's vectorised tanh: sigma(x) = (1 + tanh(x/2)) / 2.
    case kSigmoid:
      y = half * (half * x).tanh() + half;
      break;
    case kTanh:
      y = x.tanh();
      break;
    case kRelu:
      y = x.max(zero);
      break;
    case kLeakyRelu:
      y = (x > zero).select(x, alpha * x);
      break;
    case kExp:
      y = x.exp();
      break;
    case kLog:
      y = x.log();
      break;
    case kSquare:
      y = x.square();
      break;
    default:
      y = x.abs();
      break;
  }
  if (t.ShouldRecord({a})) {
    Node<Scalar>* node = t.Record(op, &UnaryBackward<Scalar>, &out, {a});
    node->iarg[0] = kind;
    node->alpha = alpha;
  }
  return out;
}

// ---- concat / slice ---------------------------------------------------------------------

template <typename Scalar>
void ConcatRowsBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  const int m1 = t.operand(n, 0).rows;
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0) += g.topRows(m1);
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1) += g.bottomRows(n.rows - m1);
}

template <typename Scalar>
void ConcatColsBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  const int n1 = t.operand(n, 0).cols;
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0) += g.leftCols(n1);
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1) += g.rightCols(n.cols - n1);
}

// iarg[0] = start.
template <typename Scalar>
void SliceRowsBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  InputGradMap(t, n, 0).middleRows(n.iarg[0], n.rows) += GradMap(n);
}

template <typename Scalar>
void SliceColsBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  InputGradMap(t, n, 0).middleCols(n.iarg[0], n.cols) += GradMap(n);
}

// ---- reductions -------------------------------------------------------------------------

enum Reduce { kAll, kPerRow, kPerColumn };

// iarg[0] = kind, alpha = 1 (sum) or 1/count (mean).
template <typename Scalar>
void ReduceBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto g = GradMap(n);
  auto dx = InputGradMap(t, n, 0);
  switch (n.iarg[0]) {
    case kAll:
      dx.array() += n.alpha * g(0, 0);
      break;
    case kPerRow:
      dx.colwise() += n.alpha * g.col(0);
      break;
    default:
      dx.rowwise() += n.alpha * g.row(0);
      break;
  }
}

template <typename Scalar>
Var<Scalar> ReduceOp(const char* op, Reduce kind, bool mean, const Var<Scalar>& a) {
  if (!a.valid()) throw Error(std::string("ad: ") + op + ": empty Var");
  if (a.size() == 0) throw Error(std::string("ad: ") + op + ": empty matrix " + ShapeOf(a));
  OpTape<Scalar> t(*a.tape());
  const int rows = kind == kPerColumn ? 1 : (kind == kPerRow ? a.rows() : 1);
  const int cols = kind == kPerRow ? 1 : (kind == kPerColumn ? a.cols() : 1);
  const Scalar count = kind == kAll ? static_cast<Scalar>(a.size())
                                    : static_cast<Scalar>(kind == kPerRow ? a.cols() : a.rows());
  const Scalar alpha = mean ? static_cast<Scalar>(1) / count : static_cast<Scalar>(1);
  Var<Scalar> out = t.NewValue(rows, cols);
  auto y = out.mutable_value();
  switch (kind) {
    case kAll:
      y(0, 0) = alpha * a.value().sum();
      break;
    case kPerRow:
      y.noalias() = alpha * a.value().rowwise().sum();
      break;
    default:
      y.noalias() = alpha * a.value().colwise().sum();
      break;
  }
  if (t.ShouldRecord({a})) {
    Node<Scalar>* node = t.Record(op, &ReduceBackward<Scalar>, &out, {a});
    node->iarg[0] = kind;
    node->alpha = alpha;
  }
  return out;
}

// ---- losses -----------------------------------------------------------------------------

template <typename Scalar>
void MseBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto p = t.operand(n, 0).map();
  const auto y = t.operand(n, 1).map();
  const Scalar c = static_cast<Scalar>(2) * n.grad[0] / static_cast<Scalar>(p.size());
  if (t.input_grad(n, 0)) InputGradMap(t, n, 0) += c * (p - y);
  if (t.input_grad(n, 1)) InputGradMap(t, n, 1) -= c * (p - y);
}

// operand 2 = the 1 x n column mask; alpha = 1 / (m * sum(mask)).
template <typename Scalar>
void MaskedMseBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const auto p = t.operand(n, 0).map();
  const auto y = t.operand(n, 1).map();
  const auto mask = t.operand(n, 2).map();
  const Scalar c = static_cast<Scalar>(2) * n.grad[0] * n.alpha;
  for (Eigen::Index j = 0; j < p.cols(); ++j) {
    if (mask(0, j) == static_cast<Scalar>(0)) continue;
    const Scalar w = c * mask(0, j);
    if (t.input_grad(n, 0)) InputGradMap(t, n, 0).col(j) += w * (p.col(j) - y.col(j));
    if (t.input_grad(n, 1)) InputGradMap(t, n, 1).col(j) -= w * (p.col(j) - y.col(j));
  }
}

// iarg[0] = arg-max row.
template <typename Scalar>
void InfNormBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  const int r = n.iarg[0];
  InputGradMap(t, n, 0).row(r).array() += n.grad[0] * t.operand(n, 0).map().row(r).array().sign();
}

// Dropout mask entry: splitmix64 of (seed, index) mapped to [0, 1).
inline double UniformHash(std::uint64_t seed, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
}

template <typename Scalar>
void DropoutBackward(OpTape<Scalar>& t, const Node<Scalar>& n) {
  InputGradMap(t, n, 0).array() +=
      GradMap(n).array() * ConstMatrixMap<Scalar>(n.saved, n.rows, n.cols).array();
}

}  // namespace

template <typename Scalar>
Var<Scalar> MatMul(const Var<Scalar>& a, const Var<Scalar>& b) {
  CheckSameTape("MatMul", a, b);
  if (a.cols() != b.rows()) ThrowShapes("MatMul", a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), b.cols());
  out.mutable_value().noalias() = a.value() * b.value();
  if (t.ShouldRecord({a, b})) t.Record("MatMul", &MatMulBackward<Scalar>, &out, {a, b});
  return out;
}

template <typename Scalar>
Var<Scalar> MatMulTN(const Var<Scalar>& a, const Var<Scalar>& b) {
  CheckSameTape("MatMulTN", a, b);
  if (a.rows() != b.rows()) ThrowShapes("MatMulTN", a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.cols(), b.cols());
  out.mutable_value().noalias() = a.value().transpose() * b.value();
  if (t.ShouldRecord({a, b})) t.Record("MatMulTN", &MatMulTNBackward<Scalar>, &out, {a, b});
  return out;
}

template <typename Scalar>
Var<Scalar> MatMulNT(const Var<Scalar>& a, const Var<Scalar>& b) {
  CheckSameTape("MatMulNT", a, b);
  if (a.cols() != b.cols()) ThrowShapes("MatMulNT", a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), b.rows());
  out.mutable_value().noalias() = a.value() * b.value().transpose();
  if (t.ShouldRecord({a, b})) t.Record("MatMulNT", &MatMulNTBackward<Scalar>, &out, {a, b});
  return out;
}

template <typename Scalar>
Var<Scalar> Add(const Var<Scalar>& a, const Var<Scalar>& b) {
  return AddOrSub("Add", a, b, static_cast<Scalar>(1));
}

template <typename Scalar>
Var<Scalar> Sub(const Var<Scalar>& a, const Var<Scalar>& b) {
  return AddOrSub("Sub", a, b, static_cast<Scalar>(-1));
}

template <typename Scalar>
Var<Scalar> Mul(const Var<Scalar>& a, const Var<Scalar>& b) {
  CheckSameTape("Mul", a, b);
  if (a.rows() != b.rows() || a.cols() != b.cols()) ThrowShapes("Mul", a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), a.cols());
  out.mutable_value().array() = a.value().array() * b.value().array();
  if (t.ShouldRecord({a, b})) t.Record("Mul", &MulBackward<Scalar>, &out, {a, b});
  return out;
}

template <typename Scalar>
Var<Scalar> Scale(const Var<Scalar>& a, Scalar c) {
  if (!a.valid()) throw Error("ad: Scale: empty Var");
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), a.cols());
  out.mutable_value() = c * a.value();
  if (t.ShouldRecord({a})) t.Record("Scale", &ScaleBackward<Scalar>, &out, {a})->alpha = c;
  return out;
}

template <typename Scalar>
Var<Scalar> Sigmoid(const Var<Scalar>& a) {
  return UnaryOp("Sigmoid", kSigmoid, a);
}
template <typename Scalar>
Var<Scalar> Tanh(const Var<Scalar>& a) {
  return UnaryOp("Tanh", kTanh, a);
}
template <typename Scalar>
Var<Scalar> Relu(const Var<Scalar>& a) {
  return UnaryOp("Relu", kRelu, a);
}
template <typename Scalar>
Var<Scalar> LeakyRelu(const Var<Scalar>& a, Scalar slope) {
  return UnaryOp("LeakyRelu", kLeakyRelu, a, slope);
}
template <typename Scalar>
Var<Scalar> Exp(const Var<Scalar>& a) {
  return UnaryOp("Exp", kExp, a);
}
template <typename Scalar>
Var<Scalar> Log(const Var<Scalar>& a) {
  return UnaryOp("Log", kLog, a);
}
template <typename Scalar>
Var<Scalar> Square(const Var<Scalar>& a) {
  return UnaryOp("Square", kSquare, a);
}
template <typename Scalar>
Var<Scalar> Abs(const Var<Scalar>& a) {
  return UnaryOp("Abs", kAbs, a);
}

template <typename Scalar>
Var<Scalar> ConcatRows(const Var<Scalar>& a, const Var<Scalar>& b) {
  CheckSameTape("ConcatRows", a, b);
  if (a.cols() != b.cols()) ThrowShapes("ConcatRows", a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows() + b.rows(), a.cols());
  out.mutable_value().topRows(a.rows()) = a.value();
  out.mutable_value().bottomRows(b.rows()) = b.value();
  if (t.ShouldRecord({a, b})) t.Record("ConcatRows", &ConcatRowsBackward<Scalar>, &out, {a, b});
  return out;
}

template <typename Scalar>
Var<Scalar> ConcatCols(const Var<Scalar>& a, const Var<Scalar>& b) {
  CheckSameTape("ConcatCols", a, b);
  if (a.rows() != b.rows()) ThrowShapes("ConcatCols", a, b);
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), a.cols() + b.cols());
  out.mutable_value().leftCols(a.cols()) = a.value();
  out.mutable_value().rightCols(b.cols()) = b.value();
  if (t.ShouldRecord({a, b})) t.Record("ConcatCols", &ConcatColsBackward<Scalar>, &out, {a, b});
  return out;
}

template <typename Scalar>
Var<Scalar> SliceRows(const Var<Scalar>& a, int start, int count) {
  if (!a.valid()) throw Error("ad: SliceRows: empty Var");
  if (start < 0 || count < 0 || start + count > a.rows()) {
    throw Error("ad: SliceRows: rows [" + std::to_string(start) + ", " +
                std::to_string(start + count) + ") outside a " + ShapeOf(a) + " matrix");
  }
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(count, a.cols());
  out.mutable_value() = a.value().middleRows(start, count);
  if (t.ShouldRecord({a}))
    t.Record("SliceRows", &SliceRowsBackward<Scalar>, &out, {a})->iarg[0] = start;
  return out;
}

template <typename Scalar>
Var<Scalar> SliceCols(const Var<Scalar>& a, int start, int count) {
  if (!a.valid()) throw Error("ad: SliceCols: empty Var");
  if (start < 0 || count < 0 || start + count > a.cols()) {
    throw Error("ad: SliceCols: columns [" + std::to_string(start) + ", " +
                std::to_string(start + count) + ") outside a " + ShapeOf(a) + " matrix");
  }
  OpTape<Scalar> t(*a.tape());
  Var<Scalar> out = t.NewValue(a.rows(), count);
  out.mutable_value() = a.value().middleCols(start, count);
  if (t.ShouldRecord({a}))
    t.Record("SliceCols", &SliceColsBackward<Scalar>, &out, {a})->iarg[0] = start;
  return out;
}

template <typename Scalar>
Var<Scalar> Sum(const Var<Scalar>& a) {
  return ReduceOp("Sum", kAll, false, a);
}
template <typename Scalar>
Var<Scalar> RowSum(const Var<Scalar>& a) {
  return ReduceOp("RowSum", kPerRow, false, a);
}
template <typename Scalar>
Var<Scalar> ColSum(const Var<Scalar>& a) {
  return ReduceOp("ColSum", kPerColumn, false, a);
}
template <typename Scalar>
Var<Scalar> Mean(const Var<Scalar>& a) {
  return ReduceOp("Mean", kAll, true, a);
}
template <typename Scalar>
Var<Scalar> RowMean(const Var<Scalar>& a) {
  return ReduceOp("RowMean", kPerRow, true, a);
}
template <typename Scalar>
Var<Scalar> ColMean(const Var<Scalar>& a) {
  return ReduceOp("ColMean", kPerColumn, true, a);
}

template <typename Scalar>
Var<Scalar> MseLoss(const Var<Scalar>& prediction, const Var<Scalar>& target) {
  CheckSameTape("MseLoss", prediction, target);
  if (prediction.rows() != target.rows() || prediction.cols() != target.cols()) {
    ThrowShapes("MseLoss", prediction, target);
  }
  if (prediction.size() == 0) throw Error("ad: MseLoss: empty matrices");
  OpTape<Scalar> t(*prediction.tape());
  Var<Scalar> out = t.NewValue(1, 1);
  out.mutable_value()(0, 0) =
      (prediction.value() - target.value()).squaredNorm() / static_cast<Scalar>(prediction.size());
  if (t.ShouldRecord({prediction, target})) {
    t.Record("MseLoss", &MseBackward<Scalar>, &out, {prediction, target});
  }
  return out;
}

template <typename Scalar>
Var<Scalar> MaskedMseLoss(const Var<Scalar>& prediction, const Var<Scalar>& target,
                          const Var<Scalar>& mask) {
  CheckSameTape("MaskedMseLoss", prediction, target);
  CheckSameTape("MaskedMseLoss", prediction, mask);
  if (prediction.rows() != target.rows() || prediction.cols() != target.cols()) {
    ThrowShapes("MaskedMseLoss", prediction, target);
  }
  if (mask.rows() != 1 || mask.cols() != prediction.cols()) {
    ThrowShapes("MaskedMseLoss", prediction, mask);
  }
  const Scalar kept = mask.value().sum();
  if (prediction.rows() == 0 || !(kept > static_cast<Scalar>(0))) {
    throw Error("ad: MaskedMseLoss: the mask keeps no entry");
  }
  OpTape<Scalar> t(*prediction.tape());
  const Scalar inverse = static_cast<Scalar>(1) / (static_cast<Scalar>(prediction.rows()) * kept);
  Var<Scalar> out = t.NewValue(1, 1);
  const auto d = prediction.value() - target.value();
  out.mutable_value()(0, 0) =
      (d.colwise().squaredNorm().array() * mask.value().array()).sum() * inverse;
  if (t.ShouldRecord({prediction, target})) {
    t.Record("MaskedMseLoss", &MaskedMseBackward<Scalar>, &out, {prediction, target, mask})->alpha =
        inverse;
  }
  return out;
}

template <typename Scalar>
Var<Scalar> InfNorm(const Var<Scalar>& a) {
  if (!a.valid()) throw Error("ad: InfNorm: empty Var");
  if (a.size() == 0) throw Error("ad: InfNorm: empty matrix " + ShapeOf(a));
  OpTape<Scalar> t(*a.tape());
  Eigen::Index row = 0;
  const Scalar norm = a.value().cwiseAbs().rowwise().sum().maxCoeff(&row);
  Var<Scalar> out = t.NewValue(1, 1);
  out.mutable_value()(0, 0) = norm;
  if (t.ShouldRecord({a})) {
    t.Record("InfNorm", &InfNormBackward<Scalar>, &out, {a})->iarg[0] = static_cast<int>(row);
  }
  return out;
}

template <typename Scalar>
Var<Scalar> Dropout(const Var<Scalar>& a, Scalar rate, std::uint64_t seed, bool training) {
  if (!a.valid()) throw Error("ad: Dropout: empty Var");
  if (!(rate >= static_cast<Scalar>(0) && rate < static_cast<Scalar>(1))) {
    const double shown = rate;  // the message does not depend on Scalar
    throw Error("ad: Dropout: rate must be in [0, 1), got " + std::to_string(shown));
  }
  if (!training || rate == static_cast<Scalar>(0)) return a;
  OpTape<Scalar> t(*a.tape());
  const bool record = t.ShouldRecord({a});
  Var<Scalar> out = t.NewValue(a.rows(), a.cols());
  Scalar* mask = record ? t.AllocateSaved(static_cast<std::size_t>(a.size())) : nullptr;
  const Scalar keep_scale = static_cast<Scalar>(1) / (static_cast<Scalar>(1) - rate);
  const Scalar* x = a.data();
  Scalar* y = out.mutable_value().data();
  for (int i = 0; i < a.size(); ++i) {
    const Scalar m = UniformHash(seed, static_cast<std::uint64_t>(i)) >= static_cast<double>(rate)
                         ? keep_scale
                         : static_cast<Scalar>(0);
    y[i] = m * x[i];
    if (mask) mask[i] = m;
  }
  if (record) t.Record("Dropout", &DropoutBackward<Scalar>, &out, {a})->saved = mask;
  return out;
}

#define DYNID_AD_INSTANTIATE_OPS(S)                         \
  template Var<S> MatMul(const Var<S>&, const Var<S>&);     \
  template Var<S> MatMulTN(const Var<S>&, const Var<S>&);   \
  template Var<S> MatMulNT(const Var<S>&, const Var<S>&);   \
  template Var<S> Add(const Var<S>&, const Var<S>&);        \
  template Var<S> Sub(const Var<S>&, const Var<S>&);        \
  template Var<S> Mul(const Var<S>&, const Var<S>&);        \
  template Var<S> Scale(const Var<S>&, S);                  \
  template Var<S> Sigmoid(const Var<S>&);                   \
  template Var<S> Tanh(const Var<S>&);                      \
  template Var<S> Relu(const Var<S>&);                      \
  template Var<S> LeakyRelu(const Var<S>&, S);              \
  template Var<S> Exp(const Var<S>&);                       \
  template Var<S> Log(const Var<S>&);                       \
  template Var<S> Square(const Var<S>&);                    \
  template Var<S> Abs(const Var<S>&);                       \
  template Var<S> ConcatRows(const Var<S>&, const Var<S>&); \
  template Var<S> ConcatCols(const Var<S>&, const Var<S>&); \
  template Var<S> SliceRows(const Var<S>&, int, int);       \
  template Var<S> SliceCols(const Var<S>&, int, int);       \
  template Var<S> Sum(const Var<S>&);                       \
  template Var<S> RowSum(const Var<S>&);                    \
  template Var<S> ColSum(const Var<S>&);                    \
  template Var<S> Mean(const Var<S>&);                      \
  template Var<S> RowMean(const Var<S>&);                   \
  template Var<S> ColMean(const Var<S>&);                   \
  template Var<S> MseLoss(const Var<S>&, const Var<S>&);    \
  template Var<S> InfNorm(const Var<S>&);                   \
  template Var<S> Dropout(const Var<S>&, S, std::uint64_t, bool);

DYNID_AD_INSTANTIATE_OPS(float)
DYNID_AD_INSTANTIATE_OPS(double)
#undef DYNID_AD_INSTANTIATE_OPS

template Var<float> MaskedMseLoss(const Var<float>&, const Var<float>&, const Var<float>&);
template Var<double> MaskedMseLoss(const Var<double>&, const Var<double>&, const Var<double>&);

}  // namespace dynid::ad
