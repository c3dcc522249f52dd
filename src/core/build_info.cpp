#include "dynid/core/build_info.h"

#include <Eigen/Core>
#include <fmt/format.h>

#include "dynid/core/version.h"

namespace dynid {

std::string VersionString() { return DYNID_VERSION_STRING; }

std::string BuildInfo() {
#ifdef NDEBUG
  constexpr const char* kBuild = "optimised";
#else
  constexpr const char* kBuild = "debug";
#endif
  return fmt::format("dynid {} (gcc {}.{}, Eigen {}.{}.{}, SIMD {}, {})", DYNID_VERSION_STRING,
                     __GNUC__, __GNUC_MINOR__, EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
                     EIGEN_MINOR_VERSION, Eigen::SimdInstructionSetsInUse(), kBuild);
}

}  // namespace dynid
