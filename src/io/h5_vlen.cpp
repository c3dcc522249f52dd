#include "io/h5_vlen.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <optional>

namespace dynid::io::h5_internal {
namespace {

std::uint64_t Le(const std::uint8_t* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

constexpr std::uint64_t Align8(std::uint64_t n) { return (n + 7) & ~std::uint64_t{7}; }

constexpr std::uint64_t kUndefinedAddress = ~std::uint64_t{0};
constexpr int kMaxHeaderChunks = 64;  // continuation blocks followed per object header

}  // namespace

RawFile::RawFile(const std::filesystem::path& path, std::uint64_t base) : base_(base) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat st {};
  if (fd_ >= 0 && ::fstat(fd_, &st) == 0) size_ = static_cast<std::uint64_t>(st.st_size);
}

RawFile::~RawFile() {
  if (fd_ >= 0) ::close(fd_);
}

bool RawFile::Read(std::uint64_t offset, std::uint64_t n, std::vector<std::uint8_t>* out) const {
  if (fd_ < 0 || offset > size_ || n > size_ - offset) return false;
  out->resize(n);
  std::uint64_t done = 0;
  while (done < n) {
    const ssize_t got =
        ::pread(fd_, out->data() + done, n - done, static_cast<off_t>(offset + done));
    if (got <= 0) return false;
    done += static_cast<std::uint64_t>(got);
  }
  return true;
}

namespace {

// String i (`length` bytes, heap object `index`) from the global heap collection `heap` (read
// from `address`) into *out; false with a reason if it is not there.
bool StringFromHeap(const std::vector<std::uint8_t>& heap, std::uint64_t index,
                    std::uint64_t length, std::uint64_t i, std::uint64_t address,
                    std::vector<std::string>* out, std::string* why) {
  // Objects: 2-byte index, 2-byte reference count, 4 reserved, 8-byte size, data padded to 8.
  std::uint64_t p = 16;
  while (p + 16 <= heap.size()) {
    const std::uint64_t object = Le(&heap[p], 2);
    const std::uint64_t size = Le(&heap[p + 8], 8);
    if (object == 0) break;  // free space: the end of the objects
    if (size > heap.size() - p - 16) break;
    if (object == index) {
      if (length > size) {
        *why = fmt::format("string {} has length {}, its heap object {} bytes", i, length, size);
        return false;
      }
      out->emplace_back(reinterpret_cast<const char*>(&heap[p + 16]),
                        static_cast<std::size_t>(length));
      return true;
    }
    p += 16 + Align8(size);
  }
  *why = fmt::format("string {}: object {} not in the global heap at {}", i, index, address);
  return false;
}

}  // namespace

const std::vector<std::uint8_t>* RawFile::GlobalHeap(std::uint64_t address, std::uint64_t i,
                                                     std::string* why) const {
  const std::uint64_t at = base_ + address;
  auto it = heaps_.find(at);
  if (it != heaps_.end()) return &it->second;
  // Collection: "GCOL", version 1, 3 reserved bytes, 8-byte collection size, objects.
  std::vector<std::uint8_t> head;
  if (!Read(at, 16, &head) || std::memcmp(head.data(), "GCOL", 4) != 0 || head[4] != 1) {
    *why = fmt::format("string {}: no global heap at address {}", i, address);
    return nullptr;
  }
  const std::uint64_t collection = Le(head.data() + 8, 8);
  std::vector<std::uint8_t> bytes;
  if (collection < 16 || !Read(at, collection, &bytes)) {
    *why = fmt::format("string {}: global heap at {} has size {}, beyond the file", i, address,
                       collection);
    return nullptr;
  }
  return &heaps_.emplace(at, std::move(bytes)).first->second;
}

bool RawFile::DecodeStrings(const std::uint8_t* descriptors, std::uint64_t count,
                            std::vector<std::string>* out, std::string* why) const {
  out->clear();
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::uint8_t* d = descriptors + 16 * i;
    const std::uint64_t length = Le(d, 4);
    const std::uint64_t address = Le(d + 4, 8);
    const std::uint64_t index = Le(d + 12, 4);
    if (length == 0) {  // empty string (HDF5 stores no heap object for it)
      out->emplace_back();
      continue;
    }
    if (address == kUndefinedAddress || address > size_ || base_ > size_ - address) {
      *why = fmt::format("string {} points outside the file", i);
      return false;
    }
    const std::vector<std::uint8_t>* heap = GlobalHeap(address, i, why);
    if (heap == nullptr || !StringFromHeap(*heap, index, length, i, address, out, why)) {
      return false;
    }
  }
  return true;
}

namespace {

// Where an object header's messages start: its version, whether messages carry a creation order,
// and its first block (absolute offset, size).
struct HeaderStart {
  int version = 0;
  bool creation_order = false;
  std::uint64_t offset = 0, size = 0;
};

// Parses the header prefix read at absolute offset `at`; false with a reason if it is not a
// version 1 or 2 object header.
bool ParseHeaderStart(const std::vector<std::uint8_t>& prefix, std::uint64_t at, HeaderStart* h,
                      std::string* why) {
  if (prefix[0] == 1) {  // v1: version, reserved, 2 count, 4 refcount, 4 size, 4 padding
    h->version = 1;
    h->offset = at + 16;
    h->size = Le(&prefix[8], 4);
    return true;
  }
  if (std::memcmp(prefix.data(), "OHDR", 4) == 0 && prefix[4] == 2) {
    h->version = 2;
    const std::uint8_t flags = prefix[5];
    std::uint64_t p = 6;
    if ((flags & 0x20) != 0) p += 16;  // access, modification, change, birth times
    if ((flags & 0x10) != 0) p += 4;   // attribute phase change values
    const int size_bytes = 1 << (flags & 0x03);
    if (p + size_bytes > prefix.size()) {
      *why = "object header outside the file";
      return false;
    }
    h->offset = at + p + size_bytes;
    h->size = Le(&prefix[p], size_bytes);
    h->creation_order = (flags & 0x04) != 0;
    return true;
  }
  // HDF5 opened the object, so this is not its header.
  *why = "unknown object header version";
  return false;
}

// An attribute message (body m, `size` bytes, message flags `flags`) in a header of
// `header_version`: nullopt if it is another attribute; else the `count` descriptors of
// attribute `name` into *data (kData), or why they cannot be had.
std::optional<RawFile::Found> MatchVlenAttribute(const std::uint8_t* m, std::uint64_t size,
                                                 std::uint64_t flags, int header_version,
                                                 const std::string& name, std::uint64_t count,
                                                 std::vector<std::uint8_t>* data,
                                                 std::string* why) {
  using Found = RawFile::Found;
  const int attr_version = m[0];
  const std::uint64_t name_size = Le(m + 2, 2), type_size = Le(m + 4, 2), space_size = Le(m + 6, 2);
  std::uint64_t q = attr_version == 3 ? 9 : 8;
  const std::uint64_t name_at = q;
  auto pad = [&](std::uint64_t n) { return attr_version == 1 ? Align8(n) : n; };
  q += pad(name_size);
  const std::uint64_t type_at = q;
  q += pad(type_size);
  q += pad(space_size);
  if (attr_version < 1 || attr_version > 3 || name_size == 0 || q > size) {
    *why = "damaged attribute message";
    return Found::kDamaged;
  }
  const std::string attr_name(reinterpret_cast<const char*>(m + name_at),
                              static_cast<std::size_t>(name_size - 1));
  if (attr_name != name) return std::nullopt;
  if ((flags & 0x02) != 0 || (attr_version >= 2 && (m[1] & 0x03) != 0)) {
    // Shared datatype or dataspace: left to HDF5 only in checksummed (version 2)
    // headers, where these flags cannot be damage.
    if (header_version == 1) {
      *why = fmt::format("attribute '{}' has a shared type (damaged?)", name);
      return Found::kDamaged;
    }
    return Found::kUnsupported;
  }
  // Datatype: class 9 (variable-length), type 1 (string), 16 bytes per element on disk.
  if (type_size < 8 || (m[type_at] & 0x0F) != 9 || (m[type_at + 1] & 0x0F) != 1 ||
      Le(m + type_at + 4, 4) != 16) {
    *why = fmt::format("attribute '{}' is not a variable-length string", name);
    return Found::kDamaged;
  }
  if (count > (size - q) / 16) {
    *why = fmt::format("attribute '{}' holds fewer strings than its dataspace", name);
    return Found::kDamaged;
  }
  data->assign(m + q, m + q + 16 * count);
  return Found::kData;
}

struct HeaderChunk {
  std::uint64_t offset, size;
};

struct MessageHead {
  std::uint64_t type, size, flags;
};

// The type, size and flags of the header message at bytes[p]: version 1 heads are 8 bytes
// (type 2, size 2, flags 1, reserved 3), version 2 heads 4 or 6 (type 1, size 2, flags 1, and
// the creation order when tracked).
MessageHead ReadMessageHead(const std::vector<std::uint8_t>& bytes, std::uint64_t p, int version) {
  if (version == 1) return {Le(&bytes[p], 2), Le(&bytes[p + 2], 2), bytes[p + 4]};
  return {bytes[p], Le(&bytes[p + 1], 2), bytes[p + 3]};
}

// The messages of header block c (`bytes`, a header of start.version) in a file of `file_size`
// bytes with user block `base`: a continuation message appends its block to *chunks; attribute
// `name` ends the search with what MatchVlenAttribute finds; nullopt to go on to the next block.
std::optional<RawFile::Found> ScanHeaderBlock(const std::vector<std::uint8_t>& bytes, std::size_t c,
                                              const HeaderStart& start, std::uint64_t file_size,
                                              std::uint64_t base, const std::string& name,
                                              std::uint64_t count, std::vector<HeaderChunk>* chunks,
                                              std::vector<std::uint8_t>* data, std::string* why) {
  using Found = RawFile::Found;
  const int version = start.version;
  std::uint64_t p = 0, end = bytes.size();
  if (version == 2 && c > 0) {  // "OCHK" continuation block
    if (end < 8 || std::memcmp(bytes.data(), "OCHK", 4) != 0) {
      *why = "damaged object header continuation";
      return Found::kDamaged;
    }
    p = 4;
    end -= 4;  // the checksum; chunk 0's size excludes it
  }
  const std::uint64_t message_head = version == 1 ? 8 : (start.creation_order ? 6 : 4);
  while (p + message_head <= end) {
    const auto [type, size, flags] = ReadMessageHead(bytes, p, version);
    const std::uint64_t body = p + message_head;
    if (size > end - body) {
      *why = "object header message beyond its block";
      return Found::kDamaged;
    }
    const std::uint8_t* m = bytes.data() + body;
    if (type == 0x10 && size >= 16) {  // continuation: address, length
      const std::uint64_t address = Le(m, 8), length = Le(m + 8, 8);
      if (address > file_size || base > file_size - address) {
        *why = "object header continuation outside the file";
        return Found::kDamaged;
      }
      chunks->push_back({base + address, length});
    } else if (type == 0x0C && size >= 8) {  // attribute
      const std::optional<Found> found =
          MatchVlenAttribute(m, size, flags, version, name, count, data, why);
      if (found.has_value()) return found;
    }
    p = body + size;
  }
  return std::nullopt;
}

}  // namespace

RawFile::Found RawFile::VlenAttributeData(std::uint64_t header, const std::string& name,
                                          std::uint64_t count, std::vector<std::uint8_t>* data,
                                          std::string* why) const {
  std::vector<HeaderChunk> chunks;
  std::vector<std::uint8_t> prefix;
  // The longest prefix: "OHDR", version, flags, 4 times, 2 phase values, 8-byte chunk size.
  if (header > size_ || base_ > size_ - header ||
      !Read(base_ + header, std::min<std::uint64_t>(34, size_ - base_ - header), &prefix) ||
      prefix.size() < 16) {
    *why = "object header outside the file";
    return Found::kDamaged;
  }
  HeaderStart start;
  if (!ParseHeaderStart(prefix, base_ + header, &start, why)) return Found::kDamaged;
  chunks.push_back({start.offset, start.size});
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    if (c >= kMaxHeaderChunks) {
      *why = "object header has too many continuation blocks";
      return Found::kDamaged;
    }
    std::vector<std::uint8_t> bytes;
    if (!Read(chunks[c].offset, chunks[c].size, &bytes)) {
      *why = "object header block beyond the end of the file";
      return Found::kDamaged;
    }
    const std::optional<Found> found =
        ScanHeaderBlock(bytes, c, start, size_, base_, name, count, &chunks, data, why);
    if (found.has_value()) return *found;
  }
  // Not in the header: dense storage, which only version-2 headers have.
  if (start.version == 1) {
    *why = fmt::format("attribute '{}' not found in its object header", name);
    return Found::kDamaged;
  }
  return Found::kUnsupported;
}

}  // namespace dynid::io::h5_internal
