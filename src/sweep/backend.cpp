#include "dynid/sweep/backend.h"

#include <fmt/format.h>

#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"

namespace dynid::sweep {

const char* SweepBackendToString(SweepBackend backend) {
  switch (backend) {
    case SweepBackend::kSlurm:
      return "slurm";
    case SweepBackend::kLocal:
      break;
  }
  return "local";
}

SweepBackend StringToSweepBackend(std::string_view name) {
  SweepBackend backend = SweepBackend::kLocal;
  if (FromName(name, kAllSweepBackends, SweepBackendToString, &backend)) return backend;
  throw Error(fmt::format("--backend must be {}, not '{}'",
                          JoinedNamesOf(kAllSweepBackends, SweepBackendToString, " or "), name));
}

}  // namespace dynid::sweep
