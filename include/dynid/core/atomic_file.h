// Atomic file output: a reader (or a crash) never sees a half-written file. Each writer
// writes a temporary file in the destination's folder, flushes it to disk and renames it over
// the destination (rename(2) is atomic within one file system). Every file dynid writes goes
// through WriteAtomically; the data module's writers use it too, which is why it lives in core.
#ifndef DYNID_CORE_ATOMIC_FILE_H_
#define DYNID_CORE_ATOMIC_FILE_H_

#include <filesystem>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

namespace dynid {

// Writes `contents` to `path` atomically. Creates missing parent folders. Throws dynid::Error
// naming the path on failure; the destination is then left as it was.
void WriteFileAtomic(const std::filesystem::path& path, std::string_view contents);

// Calls `write(temporary_path)`, then fsyncs and renames the temporary file to `path`. For
// writers that need a file name of their own (HDF5). If `write` throws, the temporary file is
// removed and the exception propagates; `path` is untouched. Temporaries that a killed process
// left in the folder are swept first (SweepStaleTemporaries).
void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write);

// The temporary name WriteAtomically uses for `path`: same folder, hidden, and naming this host
// and process (".<name>.tmp.<host>.<pid>.<n>") so that a later run can tell a dead writer's
// leftovers from a live one's.
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path);

// Removes the temporaries in `folder` whose writer was a process of this host that no longer
// runs (killed with SIGKILL, say, between write and rename). Returns how many were removed.
// Leftovers of other hosts (a shared file system) are kept: their writers may still run.
int SweepStaleTemporaries(const std::filesystem::path& folder);

// Throws dynid::Error when writing `output` would overwrite one of `inputs`: the same file by
// identity (device and inode, so links and "./" spellings count), not by name.
void CheckNotAnInput(const std::filesystem::path& output,
                     std::span<const std::filesystem::path> inputs);

// Files written together as one result (train's model.h5, history.csv and metrics.json;
// identify's --out and --residuals): each is written atomically, and if a later one fails, the
// ones this set already wrote are removed when the set is destroyed without Commit(), so a
// failed command leaves none of its outputs rather than some of them.
class OutputSet {
 public:
  OutputSet() = default;
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  ~OutputSet();

  void Write(const std::filesystem::path& path, std::string_view contents);
  void WriteWith(const std::filesystem::path& path,
                 const std::function<void(const std::filesystem::path&)>& write);
  // A file written by other means (a child process) that belongs to the set.
  void Add(const std::filesystem::path& path) { written_.push_back(path); }
  void Commit() { committed_ = true; }

 private:
  std::vector<std::filesystem::path> written_;
  bool committed_ = false;
};

}  // namespace dynid

#endif  // DYNID_CORE_ATOMIC_FILE_H_
