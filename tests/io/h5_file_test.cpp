#include "dynid/io/h5_file.h"
#include "common/error_message.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "dynid/core/error.h"

namespace dynid::io {
namespace {

namespace fs = std::filesystem;

class H5FileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("dynid_h5_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path WriteSample() {
    const fs::path p = dir_ / "sample.h5";
    H5Writer w(p);
    w.SetAttribute("/", "format", std::string("dynid-test"));
    w.SetAttribute("/", "version", std::int64_t{3});
    Eigen::MatrixXd m(2, 3);
    m << 1, 2, 3, 4, 5, 6.25;
    w.WriteMatrix("/weights/layer0/W", m);
    w.WriteMatrix("/weights/layer0/Wf", m, H5Precision::kFloat32);
    w.WriteVector("/weights/layer0/b", Eigen::Vector2d(0.5, -1.0 / 3.0));
    w.SetAttribute("/weights", "scale", 0.125);
    w.WriteStrings("/columns/inputs", {"ang_left_s0", "vel_left_s0", ""});
    w.Close();
    return p;
  }

  fs::path dir_;
};

TEST_F(H5FileTest, RoundTripKeepsValuesShapesAndStrings) {
  H5Reader r(WriteSample());
  EXPECT_EQ(r.StringAttribute("/", "format"), "dynid-test");
  EXPECT_EQ(r.IntAttribute("/", "version"), 3);
  EXPECT_EQ(r.DoubleAttribute("/weights", "scale"), 0.125);
  Eigen::MatrixXd m = r.ReadMatrix("/weights/layer0/W", 2, 3);
  EXPECT_EQ(m(0, 2), 3.0);
  EXPECT_EQ(m(1, 0), 4.0);
  EXPECT_EQ(m(1, 2), 6.25);
  EXPECT_EQ(r.ReadMatrix("/weights/layer0/Wf")(1, 1), 5.0);
  Eigen::VectorXd b = r.ReadVector("/weights/layer0/b", 2);
  EXPECT_EQ(b(1), -1.0 / 3.0);  // float64 keeps every bit
  EXPECT_EQ(r.ReadStrings("/columns/inputs"),
            (std::vector<std::string>{"ang_left_s0", "vel_left_s0", ""}));
  EXPECT_EQ(r.Children("/weights/layer0"), (std::vector<std::string>{"W", "Wf", "b"}));
  EXPECT_TRUE(r.Exists("/weights/layer0/b"));
  EXPECT_FALSE(r.Exists("/weights/layer1/b"));
  EXPECT_TRUE(r.HasAttribute("/", "format"));
  EXPECT_FALSE(r.HasAttribute("/", "nothing"));
}

using test_support::ErrorMessage;

TEST_F(H5FileTest, ShapeKindAndMissingObjectsAreNamed) {
  const fs::path p = WriteSample();
  H5Reader r(p);
  const std::string f = p.string() + ": ";
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights/layer0/W", 3, 2); }),
            f + "/weights/layer0/W: has shape 2x3, expected 3x2");
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights/layer0/b"); }),
            f + "/weights/layer0/b: has rank 1, expected 2");
  EXPECT_EQ(ErrorMessage([&] { r.ReadVector("/weights/layer0/b", 3); }),
            f + "/weights/layer0/b: has 2 entries, expected 3");
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights/layer9/W"); }), f + "/weights/layer9/W: missing");
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights"); }), f + "/weights: is not a dataset");
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/columns/inputs"); }),
            f + "/columns/inputs: is not a floating-point dataset");
  EXPECT_EQ(ErrorMessage([&] { r.StringAttribute("/", "version"); }),
            f + "/: attribute 'version' is not a string");
  EXPECT_EQ(ErrorMessage([&] { r.IntAttribute("/", "missing"); }), f + "/: attribute 'missing' missing");
}

TEST_F(H5FileTest, ForeignAndTruncatedFilesAreRejected) {
  const fs::path text = dir_ / "model.h5";
  std::ofstream(text) << "this is not HDF5\n";
  EXPECT_EQ(ErrorMessage([&] { H5Reader r(text); }),
            text.string() + ": not a readable HDF5 file (foreign or truncated)");

  const fs::path good = WriteSample();
  const fs::path cut = dir_ / "cut.h5";
  fs::copy_file(good, cut);
  fs::resize_file(cut, fs::file_size(good) / 2);
  // A truncated file either fails to open or fails on the first read: never reads garbage.
  std::string msg = ErrorMessage([&] {
    H5Reader r(cut);
    r.ReadMatrix("/weights/layer0/W", 2, 3);
    r.ReadStrings("/columns/inputs");
  });
  EXPECT_EQ(msg.rfind(cut.string() + ": ", 0), 0u) << msg;

  EXPECT_EQ(ErrorMessage([&] { H5Reader r(dir_ / "none.h5"); }),
            (dir_ / "none.h5").string() + ": no such file");
}

// Independent reader: h5py (Debian python3-h5py 3.7) must see the same (i, j) entries.
TEST_F(H5FileTest, H5pySeesRowsAndColumns) {
  if (!fs::exists("/usr/bin/python3")) GTEST_SKIP() << "no /usr/bin/python3";
  const fs::path p = WriteSample();
  std::string cmd = "/usr/bin/python3 -c \"import h5py; f = h5py.File('" + p.string() +
                    "', 'r'); w = f['weights/layer0/W']; print(w.shape, w[1, 2], "
                    "f['columns/inputs'][0].decode(), f.attrs['format'].decode())\" 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  char buf[512];
  std::string out;
  while (fgets(buf, sizeof buf, pipe) != nullptr) out += buf;
  int status = pclose(pipe);
  if (out.find("No module named") != std::string::npos) GTEST_SKIP() << "h5py missing";
  EXPECT_EQ(status, 0) << out;
  EXPECT_EQ(out, "(2, 3) 6.25 ang_left_s0 dynid-test\n");
}

}  // namespace
}  // namespace dynid::io
