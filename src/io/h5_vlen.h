// Bounded reading of HDF5 variable-length strings straight from the file bytes, for files
// without checksums (older dynid, other tools). HDF5 1.10's own variable-length read copies a
// global-heap object of the size the heap claims into a buffer sized from the element's
// length, so a damaged file overruns it (H5HG_read); here every length, address and index is
// checked against the file before a byte is copied. Formats: HDF5 file format specification
// 3.0, sections III.E (global heap), IV.A.1 (object headers v1 and v2), IV.A.2.m (attribute
// message), IV.A.2.d (datatype message).
#ifndef DYNID_SRC_IO_H5_VLEN_H_
#define DYNID_SRC_IO_H5_VLEN_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace dynid::io::h5_internal {

class RawFile {
 public:
  // `base` is the HDF5 base address (the user-block size) that file addresses are relative to.
  RawFile(const std::filesystem::path& path, std::uint64_t base);
  ~RawFile();
  RawFile(const RawFile&) = delete;
  RawFile& operator=(const RawFile&) = delete;

  std::uint64_t size() const { return size_; }
  // Reads [absolute offset, +n) if it lies inside the file.
  bool Read(std::uint64_t offset, std::uint64_t n, std::vector<std::uint8_t>* out) const;

  // Decodes `count` variable-length string elements (4-byte length, 8-byte heap address,
  // 4-byte object index each) at `descriptors`. Returns false with a reason for anything that
  // does not fit the file.
  bool DecodeStrings(const std::uint8_t* descriptors, std::uint64_t count,
                     std::vector<std::string>* out, std::string* why) const;

  enum class Found { kData, kUnsupported, kDamaged };
  // The raw data (count descriptors) of attribute `name` of the object whose header is at
  // (relative) address `header`, if it is a variable-length string attribute stored in the
  // header. kUnsupported: a layout this reader does not parse (shared or dense attributes in
  // a checksummed version-2 header; the caller falls back to HDF5); kDamaged: the header does
  // not fit the file or is not what HDF5 read (`why` says how).
  Found VlenAttributeData(std::uint64_t header, const std::string& name, std::uint64_t count,
                          std::vector<std::uint8_t>* data, std::string* why) const;

 private:
  // The global heap collection at `address` (relative to the base), read once and cached; null
  // with a reason naming string i if it is not one.
  const std::vector<std::uint8_t>* GlobalHeap(std::uint64_t address, std::uint64_t i,
                                              std::string* why) const;

  int fd_ = -1;
  std::uint64_t size_ = 0;
  std::uint64_t base_ = 0;
  mutable std::map<std::uint64_t, std::vector<std::uint8_t>> heaps_;  // collection cache
};

}  // namespace dynid::io::h5_internal

#endif  // DYNID_SRC_IO_H5_VLEN_H_
