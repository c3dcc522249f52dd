// A minimal reader of comma-separated tables with one header line of column names, used by
// the identify command until the data module's readers are merged.
#ifndef DYNID_SRC_IDENT_CSV_TABLE_H_
#define DYNID_SRC_IDENT_CSV_TABLE_H_

#include <string>

#include "dynid/data/trajectory.h"

namespace dynid::ident::internal {

// Reads `path`: header "a,b,c", then rows of numbers. Throws dynid::Error naming the file and
// line for unreadable files, wrong field counts and non-numbers.
data::Trajectory ReadCsvTable(const std::string& path);

}  // namespace dynid::ident::internal

#endif  // DYNID_SRC_IDENT_CSV_TABLE_H_
