#include "dynid/data/writer.h"

#include <fmt/format.h>

#include <filesystem>
#include <set>

#include "dynid/core/atomic_file.h"
#include "dynid/core/error.h"
#include "dynid/data/hdf5_io.h"
#include "dynid/data/text_io.h"

namespace dynid::data {
namespace fs = std::filesystem;

std::vector<std::string> WriteDataset(const Dataset& dataset, const std::string& out,
                                      const WriteOptions& options) {
  if (dataset.trajectories.empty()) throw Error(fmt::format("{}: no trajectories to write", out));
  const std::string ext = fs::path(out).extension().string();
  // Outputs never replace the inputs they were read from (checked by file identity).
  std::vector<fs::path> inputs;
  for (const Trajectory& t : dataset.trajectories) {
    const std::size_t group = t.source.rfind(":/");
    inputs.emplace_back(
        fs::exists(t.source) || group == std::string::npos ? t.source : t.source.substr(0, group));
  }
  if (ext == ".h5" || ext == ".hdf5") {
    CheckNotAnInput(out, inputs);
    WriteHdf5File(out, dataset);  // atomic itself; its messages name `out`
    return {out};
  }
  std::error_code ec;
  fs::create_directories(out, ec);
  if (!fs::is_directory(out)) {
    throw Error(fmt::format("{}: cannot create the output folder{}", out,
                            ec ? ": " + ec.message() : std::string()));
  }
  std::vector<std::string> files;
  std::set<std::string> names;
  for (const Trajectory& t : dataset.trajectories) {
    std::string name = fs::path(t.name).filename().string();
    const std::string e = fs::path(name).extension().string();
    if (e != ".csv" && e != ".txt") name += ".csv";
    if (name.empty() || !names.insert(name).second) {
      throw Error(fmt::format("{}: two trajectories would be written to '{}'", out, name));
    }
    files.push_back((fs::path(out) / name).string());
  }
  for (const std::string& f : files) CheckNotAnInput(f, inputs);
  for (std::size_t i = 0; i < files.size(); ++i) {
    WriteTextFile(files[i], dataset.trajectories[i], options.delimiter);
  }
  return files;
}

}  // namespace dynid::data
