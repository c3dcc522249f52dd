// Test helper: worst relative error between a model's parameter gradients (reverse mode) and
// central differences of its MSE loss, in double.
#ifndef DYNID_TESTS_NN_MODEL_GRADIENT_H_
#define DYNID_TESTS_NN_MODEL_GRADIENT_H_

#include <algorithm>
#include <cmath>

#include "dynid/ad/ops.h"
#include "dynid/nn/model.h"

namespace dynid::nn {

inline double WorstParameterGradientError(Model<double>& model, const Eigen::MatrixXd& x,
                                          const Eigen::MatrixXd& t, int batch,
                                          double extra_penalty_weight = 0.0) {
  auto build = [&](ad::Tape<double>& tape) {
    ad::Var<double> loss =
        ad::MseLoss(model.Forward(tape, tape.Constant(x), batch, {}), tape.Constant(t));
    if (extra_penalty_weight > 0) {
      ad::Var<double> p = model.StabilityPenalty(tape, true, 0.05);
      if (p.valid()) loss = ad::Add(loss, ad::Scale(p, extra_penalty_weight));
    }
    return loss;
  };
  auto loss = [&]() {
    ad::Tape<double> tape;
    ad::NoGradGuard guard;
    return build(tape).value()(0, 0);
  };
  ad::Tape<double> tape;
  model.parameters().ZeroGrad();
  tape.Backward(build(tape));
  VectorX<double> w, g;
  model.parameters().GetValues(&w);
  model.parameters().GetGradients(&g);
  double worst = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(w(i)));
    VectorX<double> wp = w, wm = w;
    wp(i) += h;
    wm(i) -= h;
    model.parameters().SetValues(wp);
    const double fp = loss();
    model.parameters().SetValues(wm);
    const double fm = loss();
    const double numeric = (fp - fm) / (2 * h);
    worst = std::max(worst, std::abs(numeric - g(i)) / std::max(1.0, std::abs(g(i))));
  }
  model.parameters().SetValues(w);
  return worst;
}

}  // namespace dynid::nn

#endif  // DYNID_TESTS_NN_MODEL_GRADIENT_H_
