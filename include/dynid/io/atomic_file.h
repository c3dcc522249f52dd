// Atomic file output: a reader (or a crash) never sees a half-written file. Each writer
// writes a temporary file in the destination's folder, flushes it to disk and renames it over
// the destination (rename(2) is atomic within one file system).
#ifndef DYNID_IO_ATOMIC_FILE_H_
#define DYNID_IO_ATOMIC_FILE_H_

#include <filesystem>
#include <functional>
#include <string_view>

namespace dynid::io {

// Writes `contents` to `path` atomically. Creates missing parent folders. Throws dynid::Error
// naming the path on failure; the destination is then left as it was.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view contents);

// Calls `write(temporary_path)`, then fsyncs and renames the temporary file to `path`. For
// writers that need a file name of their own (HDF5). If `write` throws, the temporary file is
// removed and the exception propagates; `path` is untouched.
void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write);

// The temporary name WriteAtomically uses for `path` (same folder, hidden, unique per process).
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path);

}  // namespace dynid::io

#endif  // DYNID_IO_ATOMIC_FILE_H_
