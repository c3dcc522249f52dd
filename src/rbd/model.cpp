#include "dynid/rbd/model.h"

#include <string>

#include "dynid/core/error.h"

namespace dynid::rbd {

const char* JointTypeToString(JointType type) {
  switch (type) {
    case JointType::kRevolute:
      return "revolute";
    case JointType::kContinuous:
      return "continuous";
    case JointType::kPrismatic:
      return "prismatic";
  }
  return "unknown";
}

void CheckJointVectorSize(const char* what, Eigen::Index size, int nq) {
  if (size != nq) {
    throw Error(std::string(what) + " has " + std::to_string(size) + " entries, the model has " +
                std::to_string(nq) + " joints");
  }
}

template class ModelTpl<double>;

}  // namespace dynid::rbd
