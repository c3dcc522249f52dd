// io's name for core's atomic writer (dynid/core/atomic_file.h), kept for the modules that
// write through io.
#ifndef DYNID_IO_ATOMIC_FILE_H_
#define DYNID_IO_ATOMIC_FILE_H_

#include "dynid/core/atomic_file.h"

namespace dynid::io {

using ::dynid::CheckNotAnInput;
using ::dynid::OutputSet;
using ::dynid::SweepStaleTemporaries;
using ::dynid::TemporaryPathFor;
using ::dynid::WriteAtomically;
using ::dynid::WriteFileAtomic;

}  // namespace dynid::io

#endif  // DYNID_IO_ATOMIC_FILE_H_
