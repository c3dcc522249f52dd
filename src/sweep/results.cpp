#include "dynid/sweep/results.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "dynid/core/error.h"
#include "dynid/core/read_file.h"
#include "dynid/io/atomic_file.h"
#include "dynid/io/file_lock.h"
#include "dynid/stats/results_csv.h"

namespace dynid::sweep {
namespace {

std::string CsvField(const std::string& s) {
  const bool quote = s.find_first_of(",\"\n\r") != std::string::npos ||
                     (!s.empty() && (s.front() == ' ' || s.back() == ' ' || s.front() == '\t'));
  if (!quote) return s;
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out + "\"";
}

std::string CsvLine(const std::vector<std::string>& fields) {
  std::string line;
  for (size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) line += ',';
    line += CsvField(fields[i]);
  }
  return line + "\n";
}

// rows of `t` re-ordered onto `header` (a superset of t.header).
std::vector<std::vector<std::string>> Reorder(const Table& t,
                                              const std::vector<std::string>& header) {
  std::vector<int> from(header.size(), -1);
  for (size_t i = 0; i < header.size(); ++i) from[i] = t.Find(header[i]);
  std::vector<std::vector<std::string>> out;
  out.reserve(t.rows.size());
  for (const auto& r : t.rows) {
    std::vector<std::string> row(header.size());
    for (size_t i = 0; i < header.size(); ++i) {
      if (from[i] >= 0 && static_cast<size_t>(from[i]) < r.size()) {
        row[i] = r[static_cast<size_t>(from[i])];
      }
    }
    out.push_back(std::move(row));
  }
  return out;
}

std::vector<std::string> UnionHeader(const std::vector<std::string>& a,
                                     const std::vector<std::string>& b) {
  std::vector<std::string> out = a;
  for (const std::string& c : b) {
    if (std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
  }
  return out;
}

std::string ReadAll(int fd, const std::filesystem::path& path) {
  std::string text;
  char buffer[65536];
  if (::lseek(fd, 0, SEEK_SET) < 0) {
    throw Error(fmt::format("{}: cannot read: {}", path.string(), ErrnoMessage(errno)));
  }
  while (true) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(fmt::format("{}: cannot read: {}", path.string(), ErrnoMessage(errno)));
    }
    if (n == 0) break;
    text.append(buffer, static_cast<size_t>(n));
  }
  return text;
}

void WriteAll(int fd, const std::string& text, const std::filesystem::path& path) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error(fmt::format("{}: cannot append: {}", path.string(), ErrnoMessage(errno)));
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    throw Error(fmt::format("{}: cannot sync: {}", path.string(), ErrnoMessage(errno)));
  }
}

std::filesystem::path LockPath(const std::filesystem::path& path) {
  return path.parent_path() / fmt::format(".{}.lock", path.filename().string());
}

}  // namespace

int Table::Find(const std::string& column) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == column) return static_cast<int>(i);
  }
  return -1;
}

Table TableOfRows(const std::vector<Row>& rows) {
  Table t;
  for (const Row& r : rows) {
    for (const auto& [k, v] : r) {
      if (std::find(t.header.begin(), t.header.end(), k) == t.header.end()) t.header.push_back(k);
    }
  }
  for (const Row& r : rows) {
    std::vector<std::string> fields(t.header.size());
    for (const auto& [k, v] : r) fields[static_cast<size_t>(t.Find(k))] = v;
    t.rows.push_back(std::move(fields));
  }
  return t;
}

Table Concatenate(const Table& a, const Table& b) {
  Table out;
  out.header = UnionHeader(a.header, b.header);
  out.rows = Reorder(a, out.header);
  for (auto& r : Reorder(b, out.header)) out.rows.push_back(std::move(r));
  return out;
}

std::string FormatCsv(const Table& table) {
  std::string out = CsvLine(table.header);
  for (const auto& r : table.rows) out += CsvLine(r);
  return out;
}

Table ParseCsv(const std::string& text, const std::string& source, bool drop_torn_last_line) {
  Table t;
  size_t start = 0;
  int line_number = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    ++line_number;
    if (end == std::string::npos) {
      if (drop_torn_last_line) break;
      end = text.size();
    }
    std::string line = text.substr(start, end - start);
    start = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    const std::string where = fmt::format("{}:{}", source, line_number);
    std::vector<std::string> fields = stats::SplitCsvLine(line, where);
    if (t.header.empty()) {
      t.header = std::move(fields);
      continue;
    }
    if (fields.size() != t.header.size()) {
      throw Error(
          fmt::format("{}: expected {} fields, found {}", where, t.header.size(), fields.size()));
    }
    t.rows.push_back(std::move(fields));
  }
  return t;
}

Table ReadCsvFile(const std::filesystem::path& path, bool drop_torn_last_line) {
  return ParseCsv(ReadFileText(path), path.string(), drop_torn_last_line);
}

void AppendRows(const std::filesystem::path& path, const Table& rows) {
  io::FileLock lock(LockPath(path), io::FileLock::Mode::kWait);
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw Error(fmt::format("{}: cannot open: {}", path.string(), ErrnoMessage(errno)));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  std::string text = ReadAll(fd, path);
  // A crash (power loss) during an earlier append can leave a line without its end: cut it.
  if (!text.empty() && text.back() != '\n') {
    const size_t keep = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
    if (::ftruncate(fd, static_cast<off_t>(keep)) != 0) {
      throw Error(fmt::format("{}: cannot truncate: {}", path.string(), ErrnoMessage(errno)));
    }
    text.resize(keep);
  }
  const Table existing = ParseCsv(text, path.string(), true);
  if (existing.header.empty()) {
    ::lseek(fd, 0, SEEK_SET);
    WriteAll(fd, FormatCsv(rows), path);
    return;
  }
  const std::vector<std::string> header = UnionHeader(existing.header, rows.header);
  if (header.size() != existing.header.size()) {
    io::WriteFileAtomic(path, FormatCsv(Concatenate(existing, rows)));
    return;
  }
  std::string lines;
  for (const auto& r : Reorder(rows, header)) lines += CsvLine(r);
  ::lseek(fd, 0, SEEK_END);
  WriteAll(fd, lines, path);
}

void ReplaceTable(const std::filesystem::path& path, const Table& table) {
  io::FileLock lock(LockPath(path), io::FileLock::Mode::kWait);
  io::WriteFileAtomic(path, FormatCsv(table));
}

}  // namespace dynid::sweep
