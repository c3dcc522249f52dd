#include "dynid/data/hdf5_io.h"

#include <H5Cpp.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "common/cli.h"
#include "common/file_size_limit.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::data {
namespace {

using test_support::TempDir;

Trajectory Make(const std::string& name, int rows, double offset) {
  Trajectory t;
  t.name = name;
  t.source = "/orig/" + name;
  t.dt = 0.01;
  t.columns = {"q", "qd", "tau"};
  t.values.resize(rows, 3);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < 3; ++j) t.values(i, j) = offset + std::sin(0.1 * i + j) / 3.0;
  }
  return t;
}

std::string ReadH5Error(const std::string& path, const ReadOptions& o = {}) {
  try {
    ReadHdf5File(path, o, nullptr);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Hdf5IoTest, RoundTripLayoutA) {
  TempDir dir;
  Dataset d;
  d.trajectories = {Make("z_last.csv", 7, 1.0), Make("a_first.csv", 5, -2.0)};
  const std::string p = dir.path() + "/d.h5";
  WriteHdf5File(p, d);
  std::vector<TrajectorySummary> s;
  std::vector<Trajectory> r = ReadHdf5File(p, {}, &s);
  ASSERT_EQ(r.size(), 2u);
  // Order from the root attribute "trajectories", not the name order.
  EXPECT_EQ(r[0].name, "z_last.csv");
  EXPECT_EQ(r[1].name, "a_first.csv");
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(r[k].columns, d.trajectories[k].columns);
    EXPECT_EQ(r[k].dt, 0.01);
    EXPECT_EQ(r[k].source, p + ":/" + d.trajectories[k].name);
    ASSERT_EQ(r[k].values.rows(), d.trajectories[k].values.rows());
    EXPECT_TRUE((r[k].values.array() == d.trajectories[k].values.array()).all());
  }
  EXPECT_EQ(s[1].format, FileFormat::kHdf5);
  EXPECT_EQ(s[1].rows, 5);
}

// Layout B (one dataset per column) and a root-level table, written with the HDF5 API.
TEST(Hdf5IoTest, LayoutBAndRootTable) {
  TempDir dir;
  const std::string p = dir.path() + "/b.h5";
  {
    H5::H5File f(p, H5F_ACC_TRUNC);
    H5::Group g = f.createGroup("run1");
    const hsize_t n[1] = {4};
    const double b[4] = {1, 2, 3, 4}, a[4] = {5, 6, 7, 8};
    g.createDataSet("b", H5::PredType::IEEE_F64LE, H5::DataSpace(1, n))
        .write(b, H5::PredType::NATIVE_DOUBLE);
    g.createDataSet("a", H5::PredType::IEEE_F64LE, H5::DataSpace(1, n))
        .write(a, H5::PredType::NATIVE_DOUBLE);
  }
  std::vector<Trajectory> r = ReadHdf5File(p, {}, nullptr);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].name, "run1");
  EXPECT_EQ(r[0].columns, (std::vector<std::string>{"a", "b"}));  // name order
  EXPECT_EQ(r[0].values(3, 0), 8.0);
  EXPECT_EQ(r[0].values(3, 1), 4.0);
  EXPECT_EQ(r[0].dt, 0.0);

  const std::string q = dir.path() + "/root.h5";
  {
    H5::H5File f(q, H5F_ACC_TRUNC);
    const hsize_t n[1] = {2};
    const int x[2] = {3, 4};
    f.createDataSet("x", H5::PredType::STD_I32LE, H5::DataSpace(1, n))
        .write(x, H5::PredType::NATIVE_INT);
  }
  r = ReadHdf5File(q, {}, nullptr);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].name, "root.h5");
  EXPECT_EQ(r[0].values(1, 0), 4.0);
}

TEST(Hdf5IoTest, BadInput) {
  TempDir dir;
  EXPECT_EQ(ReadH5Error(dir.Write("e.h5", "")), dir.path() + "/e.h5: empty file");
  EXPECT_EQ(ReadH5Error(dir.Write("t.h5", "a b\n1 2\n")), dir.path() + "/t.h5: not an HDF5 file");

  const std::string p = dir.path() + "/bad.h5";
  {
    H5::H5File f(p, H5F_ACC_TRUNC);
    H5::Group g = f.createGroup("g");
    const hsize_t n4[1] = {4}, n3[1] = {3};
    const double v[4] = {1, 2, 3, 4};
    g.createDataSet("a", H5::PredType::IEEE_F64LE, H5::DataSpace(1, n4))
        .write(v, H5::PredType::NATIVE_DOUBLE);
    g.createDataSet("b", H5::PredType::IEEE_F64LE, H5::DataSpace(1, n3))
        .write(v, H5::PredType::NATIVE_DOUBLE);
  }
  EXPECT_EQ(ReadH5Error(p), p + ":/g/b: 3 rows, expected 4 (as 'a')");

  // Layout A: a non-finite value, a wrong name count, duplicated names.
  Dataset d;
  d.trajectories = {Make("t", 4, 0.0)};
  d.trajectories[0].values(2, 1) = std::numeric_limits<double>::quiet_NaN();
  WriteHdf5File(p, d);
  EXPECT_EQ(ReadH5Error(p), p + ":/t:3:2: non-finite value nan (column 'qd')");
  ReadOptions skip;
  skip.on_bad_row = OnBadRow::kSkip;
  std::vector<TrajectorySummary> s;
  std::vector<Trajectory> r = ReadHdf5File(p, skip, &s);
  EXPECT_EQ(r[0].rows(), 3);
  ASSERT_EQ(s[0].dropped.size(), 1u);
  EXPECT_EQ(s[0].dropped[0].line, 3);

  d.trajectories[0].values(2, 1) = 0.0;
  d.trajectories[0].columns = {"q", "qd", "q"};
  WriteHdf5File(p, d);
  EXPECT_EQ(ReadH5Error(p), p + ":/t: duplicate column name 'q' (columns 1 and 3)");
  {
    H5::H5File f(p, H5F_ACC_RDWR);
    H5::DataSet ds = f.openDataSet("/t/values");
    ds.removeAttr("columns");
  }
  EXPECT_EQ(ReadH5Error(p), p + ":/t/values: missing attribute 'columns' (the column names)");

  d.trajectories.push_back(d.trajectories[0]);
  try {
    WriteHdf5File(p, d);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), p + ": two trajectories are called 't'");
  }
}

// Issue 19: mutated data files were read as different numbers. A byte changed in the values
// of a file dynid wrote is refused by its Fletcher-32 checksum, naming file and dataset.
TEST(Hdf5IoTest, DamagedValuesAreRefused) {
  TempDir dir;
  const std::string p = dir.path() + "/d.h5";
  Dataset d;
  d.trajectories = {Make("t", 6, 0.0)};
  d.trajectories[0].values(5, 2) = 123.75;
  WriteHdf5File(p, d);
  std::string bytes;
  {
    std::ifstream in(p, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const double value = 123.75;
  const size_t at = bytes.find(std::string(reinterpret_cast<const char*>(&value), 8));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 6] ^= 0x10;  // 123.75 would read as 121.75
  std::ofstream(p, std::ios::binary) << bytes;
  EXPECT_EQ(ReadH5Error(p), p + ": /t/values: damaged (checksum mismatch)");
}

// data convert to .h5 on a full disk (here: the file-size limit): one line naming the file,
// and neither the file nor its temporary is left.
TEST(Hdf5IoTest, FullDiskLeavesNothing) {
  TempDir dir;
  const std::string p = dir.path() + "/d.h5";
  Dataset d;
  d.trajectories = {Make("t", 400, 0.0)};
  std::string msg;
  {
    dynid::test_support::FileSizeLimit limit(4096);
    try {
      WriteHdf5File(p, d);
    } catch (const Error& e) {
      msg = e.what();
    }
  }
  EXPECT_EQ(msg, p + ": cannot write: File too large");
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

// Files of h5py (and of older dynid: the C++ API's defaults) hold variable-length string
// attributes in the oldest format; they are read with bounds (the crash of issue 19 was in
// HDF5's own read of them).
TEST(Hdf5IoTest, VariableLengthAttributesOfH5py) {
  TempDir dir;
  const std::string p = dir.path() + "/h5py.h5";
  const std::string cmd =
      "/usr/bin/python3 -c \"import h5py, numpy as np; f = h5py.File('" + p +
      "', 'w'); g = f.create_group('run'); g['values'] = np.arange(6.0).reshape(3, 2); "
      "g['values'].attrs['columns'] = ['q', 'qd']; g.attrs['dt'] = 0.5; "
      "f.attrs['trajectories'] = ['run']; f.close()\" 2>&1";
  const std::string out = test_support::RunShell(cmd).out;
  if (out.find("No module named") != std::string::npos) GTEST_SKIP() << "h5py missing";
  ASSERT_EQ(out, "");
  const std::vector<Trajectory> r = ReadHdf5File(p, {}, nullptr);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].columns, (std::vector<std::string>{"q", "qd"}));
  EXPECT_EQ(r[0].dt, 0.5);
  EXPECT_EQ(r[0].values(2, 1), 5.0);
}

}  // namespace
}  // namespace dynid::data
