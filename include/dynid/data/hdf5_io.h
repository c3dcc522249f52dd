// HDF5 tables: one group per trajectory (layout in docs/data.md).
//
//   /                     attribute "trajectories" (strings, optional): group order
//   /<name>/              attributes "dt" (double, optional), "source" (string, optional)
//   /<name>/values        2-D double dataset, rows = samples, with attribute "columns"
//                         (strings, one per column)                         -- layout A
//   /<name>/<column>      or one 1-D dataset per column, same length; order from the group
//                         attribute "columns" if present, else by name      -- layout B
// A file whose root holds datasets but no groups is one trajectory named after the file.
#ifndef DYNID_DATA_HDF5_IO_H_
#define DYNID_DATA_HDF5_IO_H_

#include <string>
#include <vector>

#include "dynid/data/reader.h"
#include "dynid/data/trajectory.h"

namespace dynid::data {

// Reads every trajectory of an HDF5 file (layouts A and B). Non-finite values are bad rows
// (options.on_bad_row). Errors: "file.h5:/group:row:column: message" (row and column
// 1-based) or "file.h5:/group: message". Appends one summary per trajectory (may be null).
// Safe to call from several threads (calls into HDF5 are serialised).
std::vector<Trajectory> ReadHdf5File(const std::string& path, const ReadOptions& options,
                                     std::vector<TrajectorySummary>* summaries);

// Writes layout A, one group per trajectory named Trajectory::name (must be unique, no '/'),
// with "dt" (if > 0) and "source" attributes, and the root "trajectories" order. Overwrites.
void WriteHdf5File(const std::string& path, const Dataset& dataset);

}  // namespace dynid::data

#endif  // DYNID_DATA_HDF5_IO_H_
