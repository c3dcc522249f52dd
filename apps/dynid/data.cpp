// `dynid data`: inspect and convert recordings (a thin shell over dynid::data).
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.h"
#include "dynid/core/error.h"
#include "dynid/data/info.h"
#include "dynid/data/reader.h"
#include "dynid/data/writer.h"

namespace {

namespace data = dynid::data;

struct ReadFlags {
  std::vector<std::string> paths;
  std::vector<std::string> columns;
  std::string delimiter = "auto";
  std::string header = "auto";
  std::string on_bad_row = "error";
  double dt = 0.0;
  std::string time_column;
  bool dt_per_file = false;
  int threads = 0;
};

void AddReadFlags(CLI::App* cmd, ReadFlags* f) {
  cmd->add_option("--columns", f->columns,
                  "Columns to keep, comma-separated: names, globs with * and ? "
                  "(e.g. 'ang_left_*,torq_left_s?'), or 0-based indices")
      ->delimiter(',');
  cmd->add_option("--delimiter", f->delimiter, "Text field separator: auto, whitespace or comma")
      ->check(CLI::IsMember(dynid::NamesOf(data::kAllDelimiters, data::DelimiterToString)))
      ->capture_default_str();
  cmd->add_option("--header", f->header,
                  "Text header line: auto (a non-numeric field in the first line), yes or no")
      ->check(CLI::IsMember(dynid::NamesOf(data::kAllHeaderModes, data::HeaderModeToString)))
      ->capture_default_str();
  dynid::cli::AddOnBadRowOption(
      cmd, &f->on_bad_row,
      "A row with a wrong field count, a non-numeric or a NaN/Inf value: error "
      "(stop with path:line:column: message) or skip (drop it and list it)")
      ->capture_default_str();
  cmd->add_option("--dt", f->dt, "Sampling period [s]; default: estimated (see docs/data.md)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--time-column", f->time_column,
                  "Estimate dt as the median step of this column (default: 'time' or 't' if "
                  "present, else from position/velocity pairs such as ang_*/vel_*)");
  cmd->add_flag("--dt-per-file", f->dt_per_file,
                "Give each file its own dt estimate instead of one pooled over all files");
  cmd->add_option("--threads", f->threads, "Parser threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
}

data::ReadOptions ToReadOptions(const ReadFlags& f) {
  data::ReadOptions o;
  o.columns = f.columns;
  o.delimiter = data::StringToDelimiter(f.delimiter);
  o.header = data::StringToHeaderMode(f.header);
  o.on_bad_row = data::StringToOnBadRow(f.on_bad_row);
  o.dt = f.dt;
  o.time_column = f.time_column;
  o.dt_pooled = !f.dt_per_file;
  o.threads = f.threads;
  return o;
}

// The JSON's "delimiter": the one found for a text file, "" for HDF5.
std::string DelimiterJson(const data::TrajectorySummary& s) {
  return s.format == data::FileFormat::kText ? data::DelimiterToString(s.delimiter) : "";
}

// --out-delimiter's spellings (CLI11 checks them first) as the character written.
char OutDelimiter(const std::string& name) {
  if (name == "comma") return ',';
  if (name == "space") return ' ';
  throw dynid::Error("--out-delimiter must be comma or space, not '" + name + "'");
}

nlohmann::json InfoJson(const std::vector<data::TrajectoryInfo>& info, const data::ReadSummary& s) {
  nlohmann::json files = nlohmann::json::array();
  for (const data::TrajectoryInfo& t : info) {
    nlohmann::json ranges = nlohmann::json::array();
    for (std::size_t j = 0; j < t.columns.size(); ++j) {
      ranges.push_back({{"column", t.columns[j]}, {"min", t.min[j]}, {"max", t.max[j]}});
    }
    nlohmann::json dropped = nlohmann::json::array();
    for (const data::DroppedRow& d : t.summary.dropped) {
      dropped.push_back({{"line", d.line}, {"message", d.message}});
    }
    files.push_back({{"source", t.summary.source},
                     {"name", t.summary.name},
                     {"format", data::FileFormatToString(t.summary.format)},
                     {"delimiter", DelimiterJson(t.summary)},
                     {"header", t.summary.header},
                     {"file_columns", t.summary.file_columns},
                     {"columns", t.columns},
                     {"rows", t.summary.rows},
                     {"dt", t.summary.dt},
                     {"dt_source", data::DtSourceToString(t.summary.dt_source)},
                     {"dt_method", t.summary.dt_method},
                     {"dt_file_estimate", t.summary.dt_file_estimate},
                     {"ranges", ranges},
                     {"dropped", dropped}});
  }
  return {{"trajectories", files},
          {"rows", s.rows},
          {"dropped_rows", s.dropped_rows},
          {"seconds", s.seconds}};
}

void SetupDataCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "data",
      "Inspect and convert recordings: delimited text (whitespace or comma, optional header) "
      "and HDF5 tables (a group per trajectory; layout in docs/data.md).");
  cmd->require_subcommand(1);

  // dynid data info PATH...
  auto info_flags = std::make_shared<ReadFlags>();
  auto json = std::make_shared<bool>(false);
  CLI::App* info = cmd->add_subcommand(
      "info",
      "Print per trajectory: columns (count and names), rows, sampling period and how it was "
      "obtained, per-column min/max, and bad rows. PATH is a file or a folder (its *.csv, "
      "*.txt, *.h5, *.hdf5 files, sorted by name). Fails (exit 1) on the first bad row unless "
      "--on-bad-row=skip, which lists the dropped lines.");
  info->add_option("paths", info_flags->paths, "Files or folders to read")->required();
  AddReadFlags(info, info_flags.get());
  info->add_flag("--json", *json, "Machine-readable output (one JSON object on stdout)");
  info->callback([info_flags, json]() {
    data::ReadSummary summary;
    const data::Dataset d =
        data::ReadDataset(info_flags->paths, ToReadOptions(*info_flags), &summary);
    const std::vector<data::TrajectoryInfo> described = data::DescribeDataset(d, summary);
    if (*json) {
      dynid::cli::Print(InfoJson(described, summary).dump(2) + "\n");
    } else {
      dynid::cli::Print(data::FormatInfo(described));
      dynid::cli::Print(
          fmt::format("{} trajectories, {} rows, {} bad rows dropped, read in {:.3f} s\n",
                      d.trajectories.size(), summary.rows, summary.dropped_rows, summary.seconds));
    }
  });

  // dynid data convert IN... --out OUT
  auto convert_flags = std::make_shared<ReadFlags>();
  auto out = std::make_shared<std::string>();
  auto out_delimiter = std::make_shared<std::string>("comma");
  CLI::App* convert = cmd->add_subcommand(
      "convert",
      "Convert without loss: text files -> one HDF5 file (--out FILE.h5, a group per file), or "
      "HDF5 (or text) -> a folder of text files (--out DIR, one file per trajectory, values "
      "written with %.17g). Column selection and --on-bad-row apply as in 'info'.");
  convert->add_option("paths", convert_flags->paths, "Input files or folders")->required();
  convert->add_option("--out", *out, "Output: FILE.h5 / FILE.hdf5, or a folder for text files")
      ->required();
  convert->add_option("--out-delimiter", *out_delimiter, "Text output separator: comma or space")
      ->check(CLI::IsMember({"comma", "space"}))
      ->capture_default_str();
  AddReadFlags(convert, convert_flags.get());
  convert->callback([convert_flags, out, out_delimiter]() {
    data::ReadSummary summary;
    const data::Dataset d =
        data::ReadDataset(convert_flags->paths, ToReadOptions(*convert_flags), &summary);
    data::WriteOptions w;
    w.delimiter = OutDelimiter(*out_delimiter);
    const std::vector<std::string> files = data::WriteDataset(d, *out, w);
    for (const data::TrajectorySummary& t : summary.trajectories) {
      for (const data::DroppedRow& r : t.dropped) {
        dynid::cli::Print(fmt::format("dropped: {}\n", r.message));
      }
    }
    dynid::cli::Print(fmt::format("wrote {} trajectories ({} rows) to {} file{}: {}\n",
                                  d.trajectories.size(), summary.rows, files.size(),
                                  files.size() == 1 ? "" : "s", *out));
  });
}

}  // namespace

DYNID_REGISTER_COMMAND(40, SetupDataCommand);
