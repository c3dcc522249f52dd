// Sampling-period estimates: from a time column, or from positions against velocities.
#ifndef DYNID_DATA_SAMPLING_H_
#define DYNID_DATA_SAMPLING_H_

#include <Eigen/Core>

#include <string>
#include <utility>
#include <vector>

#include "dynid/data/trajectory.h"

namespace dynid::data {

// Median of t[k+1] - t[k]. Throws dynid::Error "<source>: time column '<name>' ..." when the
// column is missing, has fewer than 2 samples or does not increase strictly (naming the row).
double EstimateDtFromTime(const Trajectory& trajectory, const std::string& time_column);

// Pairs of column indices {position, velocity} found with glob pairs {"ang_*", "vel_*"}
// (see ReadOptions::dt_pairs): the first glob pair that yields at least one pair is used.
std::vector<std::pair<Eigen::Index, Eigen::Index>> FindPositionVelocityPairs(
    const std::vector<std::string>& columns,
    const std::vector<std::pair<std::string, std::string>>& glob_pairs);

// Appends the ratios (q[k+1] - q[k-1]) / (2 qd[k]) for k = 1..n-2 where
// |qd[k]| >= min_velocity_fraction * max_k |qd[k]| (central difference against the velocity
// at the same instant; the threshold drops the samples where quantised positions make the
// ratio meaningless). Their median is a robust dt estimate.
void AppendDtRatios(const Eigen::Ref<const Eigen::VectorXd>& q,
                    const Eigen::Ref<const Eigen::VectorXd>& qd, double min_velocity_fraction,
                    std::vector<double>* ratios);

// Median (mean of the two middle values for an even count); reorders `values`. Throws on empty.
double MedianInPlace(std::vector<double>* values);

}  // namespace dynid::data

#endif  // DYNID_DATA_SAMPLING_H_
