// The central difference of a function of a vector along one coordinate, for gradient and
// Jacobian checks against numbers.
#ifndef DYNID_TESTS_COMMON_CENTRAL_DIFFERENCE_H_
#define DYNID_TESTS_COMMON_CENTRAL_DIFFERENCE_H_

#include <Eigen/Core>

namespace dynid::test_support {

// (f(x + h e_i) − f(x − h e_i)) / (2 h); f returns a double or an Eigen vector or matrix (the
// result has its type, evaluated).
template <typename F>
auto CentralDifference(const F& f, const Eigen::VectorXd& x, Eigen::Index i, double h) {
  using Value = decltype(f(x));
  Eigen::VectorXd xp = x, xm = x;
  xp(i) += h;
  xm(i) -= h;
  const Value fp = f(xp);
  const Value fm = f(xm);
  return Value((fp - fm) / (2 * h));
}

}  // namespace dynid::test_support

#endif  // DYNID_TESTS_COMMON_CENTRAL_DIFFERENCE_H_
