#include "io/h5_vlen.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "common/temp_dir.h"

namespace dynid::io::h5_internal {
namespace {

namespace fs = std::filesystem;

// A file written by HDF5 itself in the oldest format (superblock 0, object header v1: no
// checksums, what older tools write) with a variable-length string attribute of three
// elements on the root group. Returns the root group's object header address.
std::uint64_t WriteVlenAttribute(const fs::path& path, const std::vector<const char*>& values,
                                 bool latest_format) {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_libver_bounds(fapl, latest_format ? H5F_LIBVER_LATEST : H5F_LIBVER_EARLIEST,
                       H5F_LIBVER_LATEST);
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  const hsize_t n = values.size();
  const hid_t space = H5Screate_simple(1, &n, nullptr);
  const hid_t attr = H5Acreate2(file, "names", type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, type, values.data());
  H5O_info_t info;
  H5Oget_info2(file, &info, H5O_INFO_BASIC);
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  H5Fclose(file);
  H5Pclose(fapl);
  return info.addr;
}

TEST(H5VlenTest, DecodesTheStringsHdf5Wrote) {
  const fs::path dir = test_support::FreshTestDir("dynid_h5_vlen");
  for (const bool latest : {false, true}) {
    const fs::path path = dir / (latest ? "v2.h5" : "v0.h5");
    const std::uint64_t header = WriteVlenAttribute(path, {"q_left_s0", "", "tau"}, latest);
    const RawFile raw(path, 0);
    EXPECT_EQ(raw.size(), fs::file_size(path));
    std::vector<std::uint8_t> data;
    std::string why;
    ASSERT_EQ(raw.VlenAttributeData(header, "names", 3, &data, &why), RawFile::Found::kData) << why;
    ASSERT_EQ(data.size(), 3u * 16u);  // 4-byte length, 8-byte heap address, 4-byte index each
    std::vector<std::string> strings;
    ASSERT_TRUE(raw.DecodeStrings(data.data(), 3, &strings, &why)) << why;
    EXPECT_EQ(strings, (std::vector<std::string>{"q_left_s0", "", "tau"})) << path;
    // Element lengths as HDF5 stored them.
    std::uint32_t length = 0;
    std::memcpy(&length, data.data(), 4);
    EXPECT_EQ(length, 9u);
  }
}

TEST(H5VlenTest, AbsentAttributesAndBadHeadersAreNotData) {
  const fs::path path = test_support::FreshTestDir("dynid_h5_vlen") / "a.h5";
  const std::uint64_t header = WriteVlenAttribute(path, {"x"}, false);
  const RawFile raw(path, 0);
  std::vector<std::uint8_t> data;
  std::string why;
  EXPECT_NE(raw.VlenAttributeData(header, "other", 1, &data, &why), RawFile::Found::kData);
  why.clear();
  EXPECT_EQ(raw.VlenAttributeData(raw.size() + 100, "names", 1, &data, &why),
            RawFile::Found::kDamaged);
  EXPECT_EQ(why, "object header outside the file");
}

TEST(H5VlenTest, DescriptorsOutsideTheFileAreRefused) {
  const fs::path path = test_support::FreshTestDir("dynid_h5_vlen") / "a.h5";
  WriteVlenAttribute(path, {"x"}, false);
  const RawFile raw(path, 0);
  std::vector<std::uint8_t> descriptor(16, 0);
  const std::uint32_t length = 5;
  const std::uint64_t address = raw.size() + 4096;
  std::memcpy(descriptor.data(), &length, 4);
  std::memcpy(descriptor.data() + 4, &address, 8);
  std::vector<std::string> strings;
  std::string why;
  EXPECT_FALSE(raw.DecodeStrings(descriptor.data(), 1, &strings, &why));
  EXPECT_EQ(why, "string 0 points outside the file");
  // A zero length is the empty string, whatever the address.
  std::memset(descriptor.data(), 0, 4);
  ASSERT_TRUE(raw.DecodeStrings(descriptor.data(), 1, &strings, &why));
  EXPECT_EQ(strings, (std::vector<std::string>{""}));
  // Read stays inside the file.
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(raw.Read(0, 8, &bytes));
  EXPECT_EQ(bytes.size(), 8u);
  EXPECT_EQ(std::memcmp(bytes.data(), "\x89HDF\r\n\x1a\n", 8), 0);  // the HDF5 signature
  EXPECT_FALSE(raw.Read(raw.size() - 4, 8, &bytes));
}

}  // namespace
}  // namespace dynid::io::h5_internal
