// `dynid simulate <robot> --config F --out DIR` as a library call: the simulated robots of the
// studies whose recordings were not published, each configured by TOML keys with documented
// defaults (docs/simulate.md), writing recordings and truth.json.
#ifndef DYNID_SIM_SIMULATE_H_
#define DYNID_SIM_SIMULATE_H_

#include <string>
#include <vector>

#include "dynid/sim/common.h"

namespace dynid::sim {

struct RobotInfo {
  std::string name;         // as on the command line
  std::string description;  // one line
};

// The simulated robots, in the order of --help.
const std::vector<RobotInfo>& Robots();

// Every configuration key of `robot` with its default and description. Throws dynid::Error for
// an unknown robot.
std::vector<KeyDoc> RobotKeys(const std::string& robot);

struct SimulateRequest {
  std::string robot;
  std::string config;                  // TOML file; empty: every default
  std::vector<std::string> overrides;  // "key=value" (--set)
  std::string out;                     // output folder
  bool quick = false;                  // a short run for demos and smoke tests
};

struct SimulateSummary {
  std::vector<std::string> files;  // written
  Eigen::Index rows = 0;           // samples over every recording
  int recordings = 0;
  double simulated_seconds = 0.0;
  double wall_seconds = 0.0;  // simulation only (CPU of this thread), not the writing
  std::string report;         // a few lines for the terminal
};

// Reads the configuration strictly (unknown keys are errors naming the file and key), runs the
// simulator and writes its files. Throws dynid::Error.
SimulateSummary RunSimulate(const SimulateRequest& request, const ProgressCallback& progress = {});

}  // namespace dynid::sim

#endif  // DYNID_SIM_SIMULATE_H_
