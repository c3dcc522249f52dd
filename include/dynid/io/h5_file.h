// A thin, checked layer over HDF5 for dynid's files (model files, converted datasets).
// Matrices are stored as 2-D datasets of shape (rows, cols) as h5py and MATLAB show them:
// Eigen's column-major storage is transposed on the way in and out, so `f["w"][i, j]` in
// h5py is the (i, j) entry in C++. Every read checks the object's kind, rank, shape and size
// before touching memory; failures throw dynid::Error naming the file and object, with HDF5's
// own reason folded in (its error stack is never printed).
//
// Checksums: files are written in the newest HDF5 format (H5F_LIBVER_LATEST: superblock,
// object headers, chunk indexes and heaps carry checksums) with every dataset chunked and
// Fletcher-32 filtered, and strings stored fixed-length, so their bytes sit inside checksummed
// object headers or chunks instead of the unchecksummed global heap of variable-length
// strings. HDF5 verifies all of them on every read, so any damaged byte of a file dynid wrote
// is refused ("...: damaged (checksum mismatch)") instead of read as different numbers. This
// needs no format of our own and h5py verifies the same checksums. Files of older dynid
// versions and of other tools (no checksums, variable-length strings) are still read: their
// variable-length strings are decoded from the file bytes with every length and heap reference
// bounded (src/io/h5_vlen.h; never by HDF5's overrunning read), and a file in the older HDF5
// formats is first read in a forked child, refused if HDF5 dies or hangs on it there.
//
// Writing builds the file in memory (HDF5's core driver) and writes it out with plain, checked
// POSIX writes at Close(): a full disk is an error naming the file, never a failure inside HDF5
// (whose close after a failed flush crashes at exit in 1.10).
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
  // Writes `path` (replacing an existing file) at Close(); nothing is written if Close() is
  // not reached. Use with io::WriteAtomically for atomic output, passing the destination as
  // `name` so that messages name it rather than the temporary file.
  explicit H5Writer(const std::filesystem::path& path, const std::filesystem::path& name = {});
  ~H5Writer();
  H5Writer(const H5Writer&) = delete;
  H5Writer& operator=(const H5Writer&) = delete;

  // Attributes on a group or dataset ("/" is the root); the object must exist (groups are
  // created by CreateGroup or implicitly by Write*).
  void SetAttribute(const std::string& object, const std::string& name, const std::string& value);
  void SetAttribute(const std::string& object, const std::string& name, double value);
  void SetAttribute(const std::string& object, const std::string& name, std::int64_t value);
  // A 1-D string attribute (one entry per value).
  void SetAttribute(const std::string& object, const std::string& name,
                    const std::vector<std::string>& values);

  void CreateGroup(const std::string& group);  // creates missing parents
  void WriteMatrix(const std::string& dataset, const Eigen::MatrixXd& m,
                   H5Precision precision = H5Precision::kFloat64);
  void WriteVector(const std::string& dataset, const Eigen::VectorXd& v,
                   H5Precision precision = H5Precision::kFloat64);
  void WriteStrings(const std::string& dataset, const std::vector<std::string>& values);
  // Writes the file; throws dynid::Error "<name>: cannot write: <reason>" (the partial file is
  // removed).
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
  // A string attribute, scalar (one entry) or 1-D.
  std::vector<std::string> StringsAttribute(const std::string& object,
                                            const std::string& name) const;

  enum class Kind { kMissing, kGroup, kDataset, kOther };
  // What `object` is; soft and external links are kMissing (never followed).
  Kind KindOf(const std::string& object) const;
  // Dimensions of a numeric (floating-point or integer) dataset.
  std::vector<std::int64_t> NumericShape(const std::string& dataset) const;
  // True if the dataset is stored with the Fletcher-32 checksum filter (or is empty).
  bool HasChecksum(const std::string& dataset) const;

  // Reads a 2-D numeric dataset. With rows/cols ≥ 0 the shape must match exactly.
  Eigen::MatrixXd ReadMatrix(const std::string& dataset, Eigen::Index rows = -1,
                             Eigen::Index cols = -1) const;
  // Reads a 1-D dataset (or a 2-D one with a single column). With size ≥ 0 it must match.
  Eigen::VectorXd ReadVector(const std::string& dataset, Eigen::Index size = -1) const;
  std::vector<std::string> ReadStrings(const std::string& dataset) const;
  // Names of the members of a group (hard links only), sorted.
  std::vector<std::string> Children(const std::string& group) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dynid::io

#endif  // DYNID_IO_H5_FILE_H_
