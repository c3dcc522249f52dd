#include "dynid/core/read_file.h"

#include <gtest/gtest.h>

#include <fstream>

#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid {
namespace {

TEST(ReadFileTextTest, ReadsEveryByteAndNamesWhatItCannotOpen) {
  const std::filesystem::path dir = test_support::FreshTestDir("dynid_read_file");
  const std::string bytes = std::string("line 1\r\nline 2\n\0tail", 20);
  std::ofstream(dir / "f.bin", std::ios::binary) << bytes;
  EXPECT_EQ(ReadFileText(dir / "f.bin"), bytes);
  std::ofstream(dir / "empty.txt");
  EXPECT_EQ(ReadFileText(dir / "empty.txt"), "");
  try {
    ReadFileText(dir / "absent.urdf", "URDF file");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir / "absent.urdf").string() + ": cannot open the URDF file");
  }
  try {
    ReadFileText(dir / "absent.csv");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "absent.csv").string() + ": cannot open");
  }
  try {
    ReadFileText(dir, "URDF file");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), dir.string() + ": cannot open the URDF file (a folder)");
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dynid
