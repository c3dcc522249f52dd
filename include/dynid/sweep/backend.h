// Where the runs of a sweep execute: `dynid sweep run --backend` and `dynid reproduce
// --backend` (whose studies run sweeps) share these spellings.
#ifndef DYNID_SWEEP_BACKEND_H_
#define DYNID_SWEEP_BACKEND_H_

#include <string_view>

namespace dynid::sweep {

enum class SweepBackend {
  kLocal,  // child processes on this machine (runner.h)
  kSlurm,  // one Slurm job array (slurm.h)
};
inline constexpr SweepBackend kAllSweepBackends[] = {SweepBackend::kLocal, SweepBackend::kSlurm};
const char* SweepBackendToString(SweepBackend backend);  // "local", "slurm"
// "local" or "slurm"; anything else is an Error that lists them.
SweepBackend StringToSweepBackend(std::string_view name);

}  // namespace dynid::sweep

#endif  // DYNID_SWEEP_BACKEND_H_
