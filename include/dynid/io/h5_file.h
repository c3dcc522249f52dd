// A thin, checked layer over HDF5 for dynid's files (model files, converted datasets).
// Matrices are stored as 2-D datasets of shape (rows, cols) as h5py and MATLAB show them:
// Eigen's column-major storage is transposed on the way in and out, so `f["w"][i, j]` in
// h5py is the (i, j) entry in C++. Every read checks the object's kind, rank and shape before
// touching memory; failures throw dynid::Error naming the file and object.
#ifndef DYNID_IO_H5_FILE_H_
#define DYNID_IO_H5_FILE_H_

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace dynid::io {

enum class H5Precision { kFloat32, kFloat64 };

class H5Writer {
 public:
  // Creates `path`, replacing an existing file. Use with io::WriteAtomically for atomic output.
  explicit H5Writer(const std::filesystem::path& path);
  ~H5Writer();
  H5Writer(const H5Writer&) = delete;
  H5Writer& operator=(const H5Writer&) = delete;

  // Attributes on a group or dataset ("/" is the root); the object must exist (groups are
  // created by CreateGroup or implicitly by Write*).
  void SetAttribute(const std::string& object, const std::string& name, const std::string& value);
  void SetAttribute(const std::string& object, const std::string& name, double value);
  void SetAttribute(const std::string& object, const std::string& name, std::int64_t value);

  void CreateGroup(const std::string& group);  // creates missing parents
  void WriteMatrix(const std::string& dataset, const Eigen::MatrixXd& m,
                   H5Precision precision = H5Precision::kFloat64);
  void WriteVector(const std::string& dataset, const Eigen::VectorXd& v,
                   H5Precision precision = H5Precision::kFloat64);
  void WriteStrings(const std::string& dataset, const std::vector<std::string>& values);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class H5Reader {
 public:
  // Opens `path` read-only; throws "<path>: not a readable HDF5 file" for foreign or truncated
  // files.
  explicit H5Reader(const std::filesystem::path& path);
  ~H5Reader();
  H5Reader(const H5Reader&) = delete;
  H5Reader& operator=(const H5Reader&) = delete;

  const std::filesystem::path& path() const;
  bool Exists(const std::string& object) const;
  bool HasAttribute(const std::string& object, const std::string& name) const;
  std::string StringAttribute(const std::string& object, const std::string& name) const;
  double DoubleAttribute(const std::string& object, const std::string& name) const;
  std::int64_t IntAttribute(const std::string& object, const std::string& name) const;

  // Reads a 2-D float or double dataset. With rows/cols ≥ 0 the shape must match exactly.
  Eigen::MatrixXd ReadMatrix(const std::string& dataset, Eigen::Index rows = -1,
                             Eigen::Index cols = -1) const;
  // Reads a 1-D dataset (or a 2-D one with a single column). With size ≥ 0 it must match.
  Eigen::VectorXd ReadVector(const std::string& dataset, Eigen::Index size = -1) const;
  std::vector<std::string> ReadStrings(const std::string& dataset) const;
  // Names of the members of a group, sorted.
  std::vector<std::string> Children(const std::string& group) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dynid::io

#endif  // DYNID_IO_H5_FILE_H_
