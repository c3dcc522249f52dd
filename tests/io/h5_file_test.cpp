#include "dynid/io/h5_file.h"
#include "common/error_message.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "common/cli.h"
#include "common/file_size_limit.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::io {
namespace {

namespace fs = std::filesystem;

class H5FileTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test_support::FreshTestDir("dynid_h5"); }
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

// Runs a Python snippet with Debian's python3 (h5py 3.7): its output, or "" with *skip set
// when h5py is missing.
std::string RunPython(const std::string& code, bool* skip) {
  const std::string cmd = "/usr/bin/python3 -c \"" + code + "\" 2>&1";
  const std::string out = test_support::RunShell(cmd).out;
  *skip = out.find("No module named") != std::string::npos || !fs::exists("/usr/bin/python3");
  return out;
}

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
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights/layer9/W"); }),
            f + "/weights/layer9/W: missing");
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights"); }), f + "/weights: is not a dataset");
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/columns/inputs"); }),
            f + "/columns/inputs: is not a floating-point dataset");
  EXPECT_EQ(ErrorMessage([&] { r.StringAttribute("/", "version"); }),
            f + "/: attribute 'version' is not a string");
  EXPECT_EQ(ErrorMessage([&] { r.IntAttribute("/", "missing"); }),
            f + "/: attribute 'missing' missing");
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
  const test_support::CliRun r = test_support::RunShell(cmd);
  if (r.out.find("No module named") != std::string::npos) GTEST_SKIP() << "h5py missing";
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out, "(2, 3) 6.25 ang_left_s0 dynid-test\n");
}

// h5py writes fixed-length strings NUL-padded, without a terminator when a value fills its
// width: all its characters are read (a NUL-terminated memory type lost the last one), and
// its variable-length strings (attributes and datasets) are read too.
TEST_F(H5FileTest, H5pyStringsKeepEveryCharacter) {
  const fs::path p = dir_ / "h5py.h5";
  bool skip = false;
  const std::string out =
      RunPython("import h5py, numpy as np; f = h5py.File('" + p.string() +
                    "', 'w'); f.attrs['format'] = np.bytes_('dynid-model'); "
                    "f.attrs['names'] = np.array([b'ang_left_s0', b'q'], dtype='S11'); "
                    "f.attrs['title'] = 'variable'; f.attrs['list'] = ['a', 'bc']; "
                    "f['fixed'] = np.array([b'ang_left_s0', b'tau'], dtype='S11'); "
                    "f.create_dataset('vlen', data=['x', 'yz', ''], dtype=h5py.string_dtype()); "
                    "f.close()",
                &skip);
  if (skip) GTEST_SKIP() << "h5py missing";
  ASSERT_EQ(out, "");
  H5Reader r(p);
  EXPECT_EQ(r.StringAttribute("/", "format"), "dynid-model");
  EXPECT_EQ(r.StringsAttribute("/", "names"), (std::vector<std::string>{"ang_left_s0", "q"}));
  EXPECT_EQ(r.StringAttribute("/", "title"), "variable");
  EXPECT_EQ(r.StringsAttribute("/", "list"), (std::vector<std::string>{"a", "bc"}));
  EXPECT_EQ(r.ReadStrings("/fixed"), (std::vector<std::string>{"ang_left_s0", "tau"}));
  EXPECT_EQ(r.ReadStrings("/vlen"), (std::vector<std::string>{"x", "yz", ""}));

  // The newest format's object headers (version 2, "OHDR"), with creation order tracked.
  const fs::path latest = dir_ / "latest.h5";
  ASSERT_EQ(RunPython("import h5py; f = h5py.File('" + latest.string() +
                          "', 'w', libver='latest', track_order=True); "
                          "f.attrs['title'] = 'newest'; f.attrs['list'] = ['a', 'bc', 'def']; "
                          "f.close()",
                      &skip),
            "");
  H5Reader r2(latest);
  EXPECT_EQ(r2.StringAttribute("/", "title"), "newest");
  EXPECT_EQ(r2.StringsAttribute("/", "list"), (std::vector<std::string>{"a", "bc", "def"}));
}

// Every dataset dynid writes is chunked with the Fletcher-32 filter and the file is in the
// newest format (metadata checksums); h5py sees the filter and reads the values.
TEST_F(H5FileTest, WrittenFilesCarryChecksums) {
  const fs::path p = WriteSample();
  H5Reader r(p);
  EXPECT_TRUE(r.HasChecksum("/weights/layer0/W"));
  EXPECT_TRUE(r.HasChecksum("/columns/inputs"));
  bool skip = false;
  const std::string out =
      RunPython("import h5py; f = h5py.File('" + p.string() +
                    "', 'r'); d = f['weights/layer0/b']; print(d.fletcher32, d.chunks, d[1], "
                    "f.id.get_create_plist().get_version()[0])",
                &skip);
  if (skip) GTEST_SKIP() << "h5py missing";
  // Superblock version 3: the newest format (checksummed metadata).
  EXPECT_EQ(out, "True (2,) -0.3333333333333333 3\n");
}

// A damaged byte in a chunk is refused by its checksum, naming file and dataset.
TEST_F(H5FileTest, DamagedChunkIsRefused) {
  const fs::path p = WriteSample();
  std::string bytes;
  {
    std::ifstream in(p, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const double value = 6.25;  // the last entry of layer0/W, stored as float64
  const size_t at = bytes.find(std::string(reinterpret_cast<const char*>(&value), 8));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 7] ^= 0x01;
  std::ofstream(p, std::ios::binary) << bytes;
  H5Reader r(p);
  EXPECT_EQ(ErrorMessage([&] { r.ReadMatrix("/weights/layer0/W"); }),
            p.string() + ": /weights/layer0/W: damaged (checksum mismatch)");
  EXPECT_EQ(r.ReadVector("/weights/layer0/b")(0), 0.5);  // other datasets still read
}

// A write that meets a full disk (here: the file-size limit) is one line naming the file, and
// leaves no partial file.
TEST_F(H5FileTest, FailedWriteLeavesNoFile) {
  const fs::path p = dir_ / "big.h5";
  std::string msg;
  {
    test_support::FileSizeLimit limit(2000);
    msg = ErrorMessage([&] {
      H5Writer w(p, "named.h5");
      w.WriteMatrix("/m", Eigen::MatrixXd::Constant(100, 10, 1.5));
      w.Close();
    });
  }
  EXPECT_EQ(msg, "named.h5: cannot write: File too large");
  EXPECT_FALSE(fs::exists(p));
}

}  // namespace
}  // namespace dynid::io
