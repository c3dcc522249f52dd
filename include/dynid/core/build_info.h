// What this build of dynid is: version, compiler, flags that change numerics.
#ifndef DYNID_CORE_BUILD_INFO_H_
#define DYNID_CORE_BUILD_INFO_H_

#include <string>

namespace dynid {

// "0.1.0"
std::string VersionString();
// One line: version, compiler, SIMD instruction set Eigen was compiled for, build type.
std::string BuildInfo();

}  // namespace dynid

#endif  // DYNID_CORE_BUILD_INFO_H_
