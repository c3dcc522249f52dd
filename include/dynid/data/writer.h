// Writing a Dataset: one HDF5 file (layout A of hdf5_io.h) or a folder of text files.
#ifndef DYNID_DATA_WRITER_H_
#define DYNID_DATA_WRITER_H_

#include <string>
#include <vector>

#include "dynid/data/trajectory.h"

namespace dynid::data {

struct WriteOptions {
  char delimiter = ',';  // text files: ',' or ' '
};

// `out` ending in .h5 or .hdf5: one HDF5 file with a group per trajectory. Otherwise `out` is
// a folder (created if needed) and each trajectory goes to <out>/<name> as text (%.17g, so the
// doubles read back exactly), ".csv" appended unless the name ends in .csv or .txt. Text files
// carry no dt (no time column is added). Returns the files written. Throws dynid::Error.
std::vector<std::string> WriteDataset(const Dataset& dataset, const std::string& out,
                                      const WriteOptions& options = {});

}  // namespace dynid::data

#endif  // DYNID_DATA_WRITER_H_
