// A recorded trajectory: named columns of samples at a (possibly estimated) sampling period.
// Every module that reads recordings (data, rbd, ident, train) exchanges them in this form.
#ifndef DYNID_DATA_TRAJECTORY_H_
#define DYNID_DATA_TRAJECTORY_H_

#include <Eigen/Core>

#include <string>
#include <string_view>
#include <vector>

namespace dynid::data {

struct Trajectory {
  std::string name;                  // file name without folders (or HDF5 group name)
  std::string source;                // path it was read from
  std::vector<std::string> columns;  // one name per column of `values`
  Eigen::MatrixXd values;            // samples × columns (column-major: one signal contiguous)
  double dt = 0.0;                   // sampling period [s]; 0 when unknown

  Eigen::Index rows() const { return values.rows(); }
  // Index of the column called `column`, or -1.
  Eigen::Index FindColumn(std::string_view column) const;
  // Index of the column called `column`; throws dynid::Error naming the trajectory otherwise.
  Eigen::Index ColumnIndex(std::string_view column) const;
  // The column called `column` (throws as ColumnIndex).
  Eigen::VectorXd Column(std::string_view column) const;
  // Appends a column; throws dynid::Error if the name exists or the length differs.
  void AddColumn(const std::string& column, const Eigen::VectorXd& samples);
};

// A dataset is a list of trajectories (one per file or HDF5 group).
struct Dataset {
  std::vector<Trajectory> trajectories;
};

}  // namespace dynid::data

#endif  // DYNID_DATA_TRAJECTORY_H_
