#include "dynid/rbd/torques.h"

#include <string>

#include "dynid/core/error.h"
#include "dynid/rbd/algorithms.h"
#include "dynid/rbd/data.h"

namespace dynid::rbd {
namespace {

void CheckShapes(const Model& model, const Eigen::MatrixXd& q, const Eigen::MatrixXd& qd,
                 const Eigen::MatrixXd& qdd) {
  const auto shape = [](const Eigen::MatrixXd& m) {
    return std::to_string(m.rows()) + " × " + std::to_string(m.cols());
  };
  if (q.cols() != model.nq() || qd.rows() != q.rows() || qd.cols() != q.cols() ||
      qdd.rows() != q.rows() || qdd.cols() != q.cols()) {
    throw Error("trajectory shapes q " + shape(q) + ", qd " + shape(qd) + ", qdd " + shape(qdd) +
                " do not match N × " + std::to_string(model.nq()) + " joints");
  }
}

}  // namespace

Eigen::MatrixXd TrajectoryTorques(const Model& model, const Eigen::MatrixXd& q,
                                  const Eigen::MatrixXd& qd, const Eigen::MatrixXd& qdd) {
  CheckShapes(model, q, qd, qdd);
  Data data(model);
  const int n = model.nq();
  Eigen::MatrixXd tau(q.rows(), n);
  Eigen::VectorXd qk(n), qdk(n), qddk(n);
  for (Eigen::Index k = 0; k < q.rows(); ++k) {
    qk = q.row(k).transpose();
    qdk = qd.row(k).transpose();
    qddk = qdd.row(k).transpose();
    tau.row(k) = Rnea(model, data, qk, qdk, qddk).transpose();
  }
  return tau;
}

Eigen::MatrixXd TrajectoryTorques(const Model& model, const RegressorLayout& layout,
                                  const Eigen::VectorXd& pi, const Eigen::MatrixXd& q,
                                  const Eigen::MatrixXd& qd, const Eigen::MatrixXd& qdd) {
  CheckShapes(model, q, qd, qdd);
  if (pi.size() != layout.num_parameters()) {
    throw Error("parameter vector has " + std::to_string(pi.size()) + " entries, the layout has " +
                std::to_string(layout.num_parameters()));
  }
  Data data(model);
  const int n = model.nq();
  Eigen::MatrixXd tau(q.rows(), n);
  Eigen::MatrixXd Y(n, layout.num_parameters());
  Eigen::VectorXd qk(n), qdk(n), qddk(n);
  for (Eigen::Index k = 0; k < q.rows(); ++k) {
    qk = q.row(k).transpose();
    qdk = qd.row(k).transpose();
    qddk = qdd.row(k).transpose();
    Regressor(model, data, layout, qk, qdk, qddk, Y);
    tau.row(k).noalias() = (Y * pi).transpose();
  }
  return tau;
}

}  // namespace dynid::rbd
