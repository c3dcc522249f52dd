// What `dynid data info` prints: per trajectory its columns, rows, sampling period (and how
// it was obtained), per-column ranges and dropped rows.
#ifndef DYNID_DATA_INFO_H_
#define DYNID_DATA_INFO_H_

#include <string>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/data/trajectory.h"

namespace dynid::data {

struct TrajectoryInfo {
  TrajectorySummary summary;         // as read (source, rows, dt, dropped rows, ...)
  std::vector<std::string> columns;  // after selection
  std::vector<double> min;           // per column
  std::vector<double> max;           // per column
};

// One entry per trajectory; `summary` must come from the ReadDataset call that made `dataset`.
std::vector<TrajectoryInfo> DescribeDataset(const Dataset& dataset, const ReadSummary& summary);

// Human-readable report, one block per trajectory, e.g.
//   path/a.csv
//     columns: 21  ang_left_{s0,s1,e0,e1,w0,w1,w2} vel_left_{...} torq_left_{...}
//     rows: 5661 (text, whitespace-separated, header line)
//     dt: 0.0100301 s  (median of central dq/qd pooled over 12 files ...)
//     ranges:
//       ang_left_s0   -1.2 .. 0.53
//     bad rows: none
std::string FormatInfo(const std::vector<TrajectoryInfo>& info);

}  // namespace dynid::data

#endif  // DYNID_DATA_INFO_H_
