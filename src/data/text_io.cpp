#include "dynid/data/text_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <unordered_map>

#include "dynid/core/atomic_file.h"
#include "dynid/core/error.h"

namespace dynid::data {
namespace {

inline bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

// Splits a line into fields (views into the line). Whitespace: runs of blanks separate, no
// empty fields. Comma: every ',' separates, fields are trimmed (and may be empty).
template <typename F>
void ForEachField(std::string_view line, bool comma, F&& f) {
  const char* p = line.data();
  const char* end = p + line.size();
  if (comma) {
    const char* start = p;
    for (; p <= end; ++p) {
      if (p == end || *p == ',') {
        f(Trim(std::string_view(start, static_cast<std::size_t>(p - start))));
        start = p + 1;
      }
    }
    return;
  }
  while (true) {
    while (p < end && IsBlank(*p)) ++p;
    if (p == end) return;
    const char* start = p;
    while (p < end && !IsBlank(*p)) ++p;
    f(std::string_view(start, static_cast<std::size_t>(p - start)));
  }
}

enum class TokenStatus { kOk, kEmpty, kNotNumber, kNotFinite, kOutOfRange };

TokenStatus ParseDouble(std::string_view token, double* value) {
  if (token.empty()) return TokenStatus::kEmpty;
  const char* first = token.data();
  const char* last = first + token.size();
  // from_chars rejects a leading '+', which other writers emit.
  if (*first == '+' && last - first > 1 && first[1] != '-' && first[1] != '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ec == std::errc::result_out_of_range && ptr == last) return TokenStatus::kOutOfRange;
  if (ec != std::errc() || ptr != last) return TokenStatus::kNotNumber;
  if (!std::isfinite(*value)) return TokenStatus::kNotFinite;
  return TokenStatus::kOk;
}

std::string Shorten(std::string_view token) {
  if (token.size() <= 40) return std::string(token);
  return std::string(token.substr(0, 37)) + "...";
}

bool IsBlankLine(std::string_view line) {
  return std::ranges::all_of(line, [](char c) { return IsBlank(c); });
}

// The lines of a text, numbered from 1. Lines end in LF (CR LF: the CR is trimmed as a blank)
// or, in files from old Mac tools, in a lone CR: a text with no LF at all but a CR is read line
// by CR.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : p_(text.data()), end_(p_ + text.size()) {
    if (std::memchr(p_, '\n', text.size()) == nullptr &&
        std::memchr(p_, '\r', text.size()) != nullptr) {
      eol_ = '\r';
    }
  }
  bool Next(std::string_view* line) {
    if (p_ >= end_) return false;
    const char* nl =
        static_cast<const char*>(std::memchr(p_, eol_, static_cast<std::size_t>(end_ - p_)));
    const char* stop = nl == nullptr ? end_ : nl;
    *line = std::string_view(p_, static_cast<std::size_t>(stop - p_));
    p_ = nl == nullptr ? end_ : nl + 1;
    ++line_no_;
    return true;
  }
  bool NextNonBlank(std::string_view* line) {
    while (Next(line)) {
      if (!IsBlankLine(*line)) return true;
    }
    return false;
  }
  std::int64_t line_no() const { return line_no_; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  const char* p_;
  const char* end_;
  char eol_ = '\n';
  std::int64_t line_no_ = 0;
};

// A first line with an empty or non-numeric field is a header.
bool LooksLikeHeader(const std::vector<std::string_view>& fields) {
  for (std::string_view f : fields) {
    double v;
    TokenStatus st = ParseDouble(f, &v);
    if (st == TokenStatus::kNotNumber || st == TokenStatus::kEmpty) return true;
  }
  return false;
}

// The header's names (non-empty, distinct), or col0, col1, ... without a header.
std::vector<std::string> ColumnNames(const std::vector<std::string_view>& first_fields, bool header,
                                     const std::string& source, std::int64_t line_no) {
  std::vector<std::string> columns;
  const std::size_t n_fields = first_fields.size();
  if (!header) {
    for (std::size_t j = 0; j < n_fields; ++j) columns.push_back(fmt::format("col{}", j));
    return columns;
  }
  std::unordered_map<std::string_view, std::size_t> seen;
  for (std::size_t j = 0; j < n_fields; ++j) {
    if (first_fields[j].empty()) {
      throw Error(fmt::format("{}:{}:{}: empty column name", source, line_no, j + 1));
    }
    auto [it, inserted] = seen.emplace(first_fields[j], j);
    if (!inserted) {
      throw Error(fmt::format("{}:{}:{}: duplicate column name '{}' (also column {})", source,
                              line_no, j + 1, first_fields[j], it->second + 1));
    }
    columns.emplace_back(first_fields[j]);
  }
  return columns;
}

// Parses a data line into *row (one value per column); returns why it is bad, or "".
std::string ParseRow(std::string_view line, bool comma, const std::vector<std::string>& columns,
                     const std::string& source, std::int64_t line_no, std::vector<double>* row) {
  const std::size_t n_fields = columns.size();
  std::size_t count = 0;
  std::size_t bad_field = 0;  // 1-based; 0 = none
  TokenStatus bad_status = TokenStatus::kOk;
  std::string_view bad_token;
  ForEachField(line, comma, [&](std::string_view f) {
    if (count < n_fields && bad_field == 0) {
      TokenStatus st = ParseDouble(f, &(*row)[count]);
      if (st != TokenStatus::kOk) {
        bad_field = count + 1;
        bad_status = st;
        bad_token = f;
      }
    }
    ++count;
  });
  // A wrong count comes first: the fields cannot be trusted to be in their columns.
  if (count != n_fields) {
    return fmt::format("{}:{}: expected {} fields, found {}", source, line_no, n_fields, count);
  }
  if (bad_field == 0) return {};
  const std::string& name = columns[bad_field - 1];
  switch (bad_status) {
    case TokenStatus::kEmpty:
      return fmt::format("{}:{}:{}: empty field (column '{}')", source, line_no, bad_field, name);
    case TokenStatus::kNotFinite:
      return fmt::format("{}:{}:{}: non-finite value '{}' (column '{}')", source, line_no,
                         bad_field, Shorten(bad_token), name);
    case TokenStatus::kOutOfRange:
      return fmt::format("{}:{}:{}: value '{}' out of the double range (column '{}')", source,
                         line_no, bad_field, Shorten(bad_token), name);
    default:
      return fmt::format("{}:{}:{}: non-numeric value '{}' (column '{}')", source, line_no,
                         bad_field, Shorten(bad_token), name);
  }
}

}  // namespace

Trajectory ParseText(std::string_view text, const std::string& source, const ReadOptions& options,
                     TrajectorySummary* summary) {
  Trajectory t;
  t.source = source;
  {
    const std::size_t slash = source.find_last_of('/');
    t.name = slash == std::string::npos ? source : source.substr(slash + 1);
  }
  TrajectorySummary local;
  TrajectorySummary& s = summary != nullptr ? *summary : local;
  s.source = source;
  s.name = t.name;
  s.format = FileFormat::kText;

  // A UTF-8 byte order mark (spreadsheet exports write one) is not part of the first column's
  // name.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  LineReader lines(text);
  std::string_view line;
  if (!lines.NextNonBlank(&line)) throw Error(fmt::format("{}: empty file", source));

  bool comma = options.delimiter == Delimiter::kComma;
  if (options.delimiter == Delimiter::kAuto) comma = line.find(',') != std::string_view::npos;
  s.delimiter = comma ? Delimiter::kComma : Delimiter::kWhitespace;

  std::vector<std::string_view> first_fields;
  ForEachField(line, comma, [&](std::string_view f) { first_fields.push_back(f); });
  const bool header = options.header == HeaderMode::kYes ||
                      (options.header == HeaderMode::kAuto && LooksLikeHeader(first_fields));
  s.header = header;
  const std::size_t n_fields = first_fields.size();
  t.columns = ColumnNames(first_fields, header, source, lines.line_no());
  s.file_columns = static_cast<Eigen::Index>(n_fields);

  // Row-major buffer, transposed once at the end into the column-major matrix.
  std::vector<double> buffer;
  buffer.reserve(n_fields * (lines.remaining() / (n_fields * 16 + 1) + 16));
  std::vector<double> row(n_fields);
  Eigen::Index rows = 0;
  auto handle = [&](std::string_view data_line) {
    std::string message = ParseRow(data_line, comma, t.columns, source, lines.line_no(), &row);
    if (message.empty()) {
      buffer.insert(buffer.end(), row.begin(), row.end());
      ++rows;
      return;
    }
    if (options.on_bad_row == OnBadRow::kError) throw Error(message);
    s.dropped.push_back({lines.line_no(), std::move(message)});
  };
  if (!header) handle(line);
  while (lines.NextNonBlank(&line)) handle(line);
  if (rows == 0) {
    if (s.dropped.empty()) throw Error(fmt::format("{}: no data rows", source));
    throw Error(fmt::format("{}: no valid data rows ({} dropped, first: {})", source,
                            s.dropped.size(), s.dropped.front().message));
  }
  t.values =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          buffer.data(), rows, static_cast<Eigen::Index>(n_fields));
  s.rows = rows;
  return t;
}

Trajectory ReadTextFile(const std::string& path, const ReadOptions& options,
                        TrajectorySummary* summary) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  if (!file) throw Error(fmt::format("{}: cannot open: {}", path, ErrnoMessage(errno)));
  std::string text;
  char chunk[1 << 16];
  std::size_t n;
  if (std::fseek(file.get(), 0, SEEK_END) == 0) {
    const auto size = std::ftell(file.get());
    if (size > 0) text.reserve(static_cast<std::size_t>(size));
    if (std::fseek(file.get(), 0, SEEK_SET) != 0) {
      throw Error(fmt::format("{}: cannot seek: {}", path, ErrnoMessage(errno)));
    }
  }
  while ((n = std::fread(chunk, 1, sizeof chunk, file.get())) > 0) text.append(chunk, n);
  if (std::ferror(file.get()) != 0) throw Error(fmt::format("{}: read error", path));
  return ParseText(text, path, options, summary);
}

namespace {

// Throws unless every column name can be written with `delimiter` (',' or ' ').
void CheckWritable(const std::string& path, const Trajectory& trajectory, char delimiter) {
  if (delimiter != ',' && delimiter != ' ') {
    throw Error(fmt::format("{}: delimiter must be ',' or ' '", path));
  }
  for (const std::string& c : trajectory.columns) {
    if (c.find_first_of(delimiter == ',' ? ",\n\r" : " \t\n\r") != std::string::npos || c.empty()) {
      throw Error(
          fmt::format("{}: column name '{}' cannot be written with this delimiter", path, c));
    }
  }
}

// The header line and the rows (17 significant digits: they read back to the same bits),
// written to `file` about 1 MiB at a time; a failed write throws "<path>: cannot write: <reason>".
void WriteRows(std::FILE* file, const std::string& path, const Trajectory& trajectory,
               char delimiter) {
  auto fail = [&]() {
    throw Error(fmt::format("{}: cannot write: {}", path, ErrnoMessage(errno)));
  };
  fmt::memory_buffer out;
  for (std::size_t j = 0; j < trajectory.columns.size(); ++j) {
    if (j > 0) out.push_back(delimiter);
    fmt::format_to(std::back_inserter(out), "{}", trajectory.columns[j]);
  }
  out.push_back('\n');
  const Eigen::MatrixXd& v = trajectory.values;
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    for (Eigen::Index j = 0; j < v.cols(); ++j) {
      if (j > 0) out.push_back(delimiter);
      fmt::format_to(std::back_inserter(out), "{:.17g}", v(i, j));
    }
    out.push_back('\n');
    if (out.size() > (1 << 20)) {
      if (std::fwrite(out.data(), 1, out.size(), file) != out.size()) fail();
      out.clear();
    }
  }
  if (std::fwrite(out.data(), 1, out.size(), file) != out.size() || std::fflush(file) != 0) {
    fail();
  }
}

}  // namespace

void WriteTextFile(const std::string& path, const Trajectory& trajectory, char delimiter) {
  CheckWritable(path, trajectory, delimiter);
  // Through a temporary and a rename: a full disk or a kill mid-write never leaves a truncated
  // file that reads back as a valid, shorter recording.
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(tmp.c_str(), "wb"),
                                                         &std::fclose);
    if (!file) throw Error(fmt::format("{}: cannot create: {}", path, ErrnoMessage(errno)));
    WriteRows(file.get(), path, trajectory, delimiter);
    if (std::fclose(file.release()) != 0) {
      throw Error(fmt::format("{}: cannot write: {}", path, ErrnoMessage(errno)));
    }
  });
}

}  // namespace dynid::data
