#include "dynid/ad/jacobian.h"

#include "dynid/core/error.h"

namespace dynid::ad {

template <typename Scalar>
Eigen::Index FeedForwardSpec<Scalar>::num_parameters() const {
  Eigen::Index p = 0;
  for (const auto& l : layers) p += l.W.size() + l.b.size();
  return p;
}

template <typename Scalar>
bool FeedForwardSpec<Scalar>::IsValid(std::string* error) const {
  if (layers.empty()) {
    *error = "feed-forward spec has no layers";
    return false;
  }
  for (std::size_t m = 0; m < layers.size(); ++m) {
    const auto& l = layers[m];
    const std::string name = "layer " + std::to_string(m + 1);
    if (l.b.rows() != l.W.rows() || l.b.cols() != 1) {
      *error = name + ": b must be " + std::to_string(l.W.rows()) + "x1, got " +
               std::to_string(l.b.rows()) + "x" + std::to_string(l.b.cols());
      return false;
    }
    if (m > 0 && l.W.cols() != layers[m - 1].W.rows()) {
      *error = name + ": W has " + std::to_string(l.W.cols()) + " columns but layer " +
               std::to_string(m) + " has " + std::to_string(layers[m - 1].W.rows()) + " outputs";
      return false;
    }
  }
  return true;
}

namespace {

template <typename Scalar>
void CheckSpec(const FeedForwardSpec<Scalar>& spec, Eigen::Index input_rows) {
  std::string error;
  if (!spec.IsValid(&error)) throw Error("ad: " + error);
  if (input_rows != spec.num_inputs()) {
    throw Error("ad: feed-forward inputs have " + std::to_string(input_rows) +
                " rows but the network takes " + std::to_string(spec.num_inputs()));
  }
}

template <typename Scalar>
void Activate(Activation f, Scalar slope, const MatrixX<Scalar>& n, MatrixX<Scalar>* a,
              MatrixX<Scalar>* da) {
  const Scalar one(1), half(0.5), zero(0);
  switch (f) {
    case Activation::kLinear:
      *a = n;
      if (da) da->setOnes(n.rows(), n.cols());
      break;
    case Activation::kTanh:
      *a = n.array().tanh().matrix();
      if (da) *da = (one - a->array().square()).matrix();
      break;
    case Activation::kSigmoid:
      *a = (half * (half * n.array()).tanh() + half).matrix();
      if (da) *da = (a->array() * (one - a->array())).matrix();
      break;
    case Activation::kRelu:
      *a = n.array().max(zero).matrix();
      if (da) *da = (n.array() > zero).template cast<Scalar>().matrix();
      break;
    case Activation::kLeakyRelu:
      *a = (n.array() > zero).select(n.array(), slope * n.array()).matrix();
      if (da) {
        *da = (n.array() > zero)
                  .select(MatrixX<Scalar>::Ones(n.rows(), n.cols()).array(), slope)
                  .matrix();
      }
      break;
  }
}

}  // namespace

template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, 1> PackParameters(const FeedForwardSpec<Scalar>& spec) {
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> w(spec.num_parameters());
  Eigen::Index off = 0;
  for (const auto& l : spec.layers) {
    w.segment(off, l.W.size()) = l.W.reshaped();
    off += l.W.size();
    w.segment(off, l.b.size()) = l.b.reshaped();
    off += l.b.size();
  }
  return w;
}

template <typename Scalar>
void UnpackParameters(const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& w,
                      FeedForwardSpec<Scalar>* spec) {
  if (w.size() != spec->num_parameters()) {
    throw Error("ad: parameter vector has " + std::to_string(w.size()) +
                " entries but the network has " + std::to_string(spec->num_parameters()));
  }
  Eigen::Index off = 0;
  for (auto& l : spec->layers) {
    l.W.reshaped() = w.segment(off, l.W.size());
    off += l.W.size();
    l.b.reshaped() = w.segment(off, l.b.size());
    off += l.b.size();
  }
}

template <typename Scalar>
MatrixX<Scalar> FeedForward(const FeedForwardSpec<Scalar>& spec, const MatrixX<Scalar>& X) {
  CheckSpec(spec, X.rows());
  MatrixX<Scalar> a = X, n;
  for (const auto& l : spec.layers) {
    n = l.W * a;
    n.colwise() += l.b.col(0);
    Activate<Scalar>(l.activation, l.leaky_slope, n, &a, nullptr);
  }
  return a;
}

template <typename Scalar>
void PerSampleJacobian(const FeedForwardSpec<Scalar>& spec, const MatrixX<Scalar>& X,
                       MatrixX<Scalar>* outputs, MatrixX<Scalar>* jacobian) {
  CheckSpec(spec, X.rows());
  const std::size_t M = spec.layers.size();
  const Eigen::Index N = X.cols();
  const int n_out = spec.num_outputs();
  // Forward: a[0] = X, a[m] = f(W_m a[m-1] + b_m); Fdot[m] = f'(n_m) (all samples).
  std::vector<MatrixX<Scalar>> a(M + 1), fdot(M + 1);
  a[0] = X;
  MatrixX<Scalar> n;
  for (std::size_t m = 1; m <= M; ++m) {
    const auto& l = spec.layers[m - 1];
    n.noalias() = l.W * a[m - 1];
    n.colwise() += l.b.col(0);
    Activate<Scalar>(l.activation, l.leaky_slope, n, &a[m], &fdot[m]);
  }
  *outputs = a[M];

  // Column offsets of each layer's W and b in the parameter vector.
  std::vector<Eigen::Index> offset(M + 1);
  offset[0] = 0;
  for (std::size_t m = 0; m < M; ++m) {
    offset[m + 1] = offset[m] + spec.layers[m].W.size() + spec.layers[m].b.size();
  }
  jacobian->resize(N * n_out, spec.num_parameters());
  using Strided = Eigen::Map<MatrixX<Scalar>, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
  MatrixX<Scalar> S, next;
  for (int h = 0; h < n_out; ++h) {
    // Rows q * n_out + h of J, as an N x P view.
    Strided J(jacobian->data() + h, N, jacobian->cols(),
              Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(jacobian->rows(), n_out));
    // Sensitivities of output h (Hagan & Menhaj): S^M = Fdot^M e_h, S^m = Fdot^m (W^{m+1})^T
    // S^{m+1}.
    S.setZero(a[M].rows(), N);
    S.row(h) = fdot[M].row(h);
    for (std::size_t m = M; m >= 1; --m) {
      const auto& l = spec.layers[m - 1];
      const Eigen::Index rows = l.W.rows();
      const MatrixX<Scalar>& prev = a[m - 1];
      // d y / d W^m_ij = S_i a^{m-1}_j for each sample: column j*rows + i.
      for (Eigen::Index j = 0; j < l.W.cols(); ++j) {
        J.middleCols(offset[m - 1] + j * rows, rows) =
            (S.array().rowwise() * prev.row(j).array()).matrix().transpose();
      }
      J.middleCols(offset[m - 1] + l.W.size(), rows) = S.transpose();
      if (m > 1) {
        next.noalias() = l.W.transpose() * S;
        S = (fdot[m - 1].array() * next.array()).matrix();
      }
    }
  }
}

#define DYNID_AD_INSTANTIATE_JACOBIAN(S)                                                           \
  template struct FeedForwardSpec<S>;                                                              \
  template Eigen::Matrix<S, Eigen::Dynamic, 1> PackParameters(const FeedForwardSpec<S>&);          \
  template void UnpackParameters(const Eigen::Matrix<S, Eigen::Dynamic, 1>&, FeedForwardSpec<S>*); \
  template MatrixX<S> FeedForward(const FeedForwardSpec<S>&, const MatrixX<S>&);                   \
  template void PerSampleJacobian(const FeedForwardSpec<S>&, const MatrixX<S>&, MatrixX<S>*,       \
                                  MatrixX<S>*);

DYNID_AD_INSTANTIATE_JACOBIAN(float)
DYNID_AD_INSTANTIATE_JACOBIAN(double)
#undef DYNID_AD_INSTANTIATE_JACOBIAN

}  // namespace dynid::ad
