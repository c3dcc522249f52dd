// Delimited text files: a fast reader (whole file in memory, std::from_chars per value) and a
// lossless writer (%.17g).
#ifndef DYNID_DATA_TEXT_IO_H_
#define DYNID_DATA_TEXT_IO_H_

#include <string>
#include <string_view>

#include "dynid/data/reader.h"
#include "dynid/data/trajectory.h"

namespace dynid::data {

// Parses `text` (the content of the file `source`, used in messages and Trajectory::source)
// with options.delimiter, options.header and options.on_bad_row; other options are ignored.
// Lines end in "\n" or "\r\n", or in "\r" alone when the text holds no "\n"; blank lines are
// ignored (but counted for line numbers). A leading UTF-8 byte order mark is skipped.
// Throws dynid::Error "source:line:column: message" (see reader.h). `summary` may be null.
Trajectory ParseText(std::string_view text, const std::string& source, const ReadOptions& options,
                     TrajectorySummary* summary);

// Reads the whole file and parses it with ParseText.
Trajectory ReadTextFile(const std::string& path, const ReadOptions& options,
                        TrajectorySummary* summary);

// Writes a header line and one line per row, values as %.17g (reading them back gives the
// same doubles), separated by `delimiter` (',' or ' '), lines ending in '\n'.
// Written atomically (a temporary renamed over `path`): never a half-written file.
void WriteTextFile(const std::string& path, const Trajectory& trajectory, char delimiter = ',');

}  // namespace dynid::data

#endif  // DYNID_DATA_TEXT_IO_H_
