#include "dynid/io/model_file.h"
#include "common/error_message.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <utility>

#include "common/file_size_limit.h"
#include "common/temp_dir.h"
#include "dynid/core/error.h"

namespace dynid::io {
namespace {

namespace fs = std::filesystem;

using test_support::ErrorMessage;

class ModelFileTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test_support::FreshTestDir("dynid_model"); }
  void TearDown() override { fs::remove_all(dir_); }

  static ModelFile Sample() {
    ModelFile m;
    m.kind = "brnn";
    m.architecture = {{"units", 3}, {"past", 5}, {"future", 5}};
    m.input_columns = {"ang_left_s0", "vel_left_s0"};
    m.output_columns = {"torq_left_s0"};
    m.input_scaling = {ScalingKind::kZScore, Eigen::Vector2d(0.5, -1.0),
                       Eigen::Vector2d(2.0, 0.25)};
    m.output_scaling = {ScalingKind::kNone, Eigen::VectorXd(), Eigen::VectorXd()};
    m.weights["gru_fwd/W"] = Eigen::MatrixXd::Constant(9, 2, 0.375);
    m.weights["gru_fwd/b"] = Eigen::MatrixXd::Constant(9, 1, -1.5);
    m.weights["dense/W"] = Eigen::MatrixXd::Constant(1, 6, 0.125);
    m.provenance = {{"seed", 7}};
    return m;
  }
  fs::path dir_;
};

TEST_F(ModelFileTest, RoundTrip) {
  const fs::path p = dir_ / "model.h5";
  WriteModelFile(p, Sample());
  ModelFile m = ReadModelFile(p);
  EXPECT_EQ(m.kind, "brnn");
  EXPECT_EQ(m.architecture["units"], 3);
  EXPECT_EQ(m.input_columns, Sample().input_columns);
  EXPECT_EQ(m.output_columns, Sample().output_columns);
  EXPECT_EQ(m.input_scaling.kind, ScalingKind::kZScore);
  EXPECT_EQ(m.input_scaling.scale(1), 0.25);
  EXPECT_EQ(m.output_scaling.kind, ScalingKind::kNone);
  ASSERT_EQ(m.weights.size(), 3u);
  EXPECT_EQ(m.Weight("gru_fwd/W", 9, 2)(8, 1), 0.375);
  EXPECT_EQ(m.Weight("gru_fwd/b", 9, 1)(0, 0), -1.5);
  EXPECT_EQ(m.provenance["seed"], 7);
}

// Documents (a [physics] model's URDF) come back byte for byte, in a version-3 file; a model
// without documents stays version 2, which older dynid reads.
TEST_F(ModelFileTest, DocumentsRoundTripAndRaiseTheVersion) {
  const fs::path plain = dir_ / "plain.h5", with = dir_ / "with.h5";
  WriteModelFile(plain, Sample());
  ModelFile m = Sample();
  std::string urdf = "<robot name=\"r\">\n  <link name=\"a\"/>\n</robot>\n";
  urdf += std::string(70000, ' ') + "<!-- longer than an HDF5 compact attribute -->\n";
  m.documents["physics_urdf"] = urdf;
  m.documents["physics_parameters"] = R"({"parameters": {}})";
  WriteModelFile(with, m);
  EXPECT_EQ(H5Reader(plain).IntAttribute("/", "format_version"), 2);
  EXPECT_EQ(H5Reader(with).IntAttribute("/", "format_version"), 3);
  const ModelFile back = ReadModelFile(with);
  EXPECT_EQ(back.documents, m.documents);
  EXPECT_EQ(back.format_version, 3);
  // A model that asks for a newer version (a [physics] part with a kinematics delay) gets it.
  const fs::path four = dir_ / "four.h5";
  m.format_version = 4;
  WriteModelFile(four, m);
  EXPECT_EQ(H5Reader(four).IntAttribute("/", "format_version"), 4);
  EXPECT_EQ(ReadModelFile(four).documents, back.documents);
  m.format_version = 0;
  EXPECT_TRUE(ReadModelFile(plain).documents.empty());
  m.documents = {{"bad/name", "x"}};
  EXPECT_THROW(WriteModelFile(dir_ / "bad.h5", m), Error);
  EXPECT_FALSE(fs::exists(dir_ / "bad.h5"));
}

// Arrays (an ESID model's input support) come back bit for bit as float64 (the weights of
// Sample() are float32), checksummed, in a version-3 file; a bad name is refused before writing.
TEST_F(ModelFileTest, ArraysRoundTripAsFloat64) {
  ModelFile m = Sample();
  m.arrays["input_support"] = (Eigen::MatrixXd(2, 3) << 1.0 / 3.0, 2, 3, 4, 5, 1e-300).finished();
  WriteModelFile(dir_ / "arrays.h5", m);
  EXPECT_EQ(H5Reader(dir_ / "arrays.h5").IntAttribute("/", "format_version"), 3);
  const ModelFile back = ReadModelFile(dir_ / "arrays.h5");
  ASSERT_EQ(back.arrays.size(), 1u);
  EXPECT_EQ(back.arrays.at("input_support"), m.arrays.at("input_support"));
  EXPECT_TRUE(back.documents.empty());
  EXPECT_TRUE(ReadModelFile(dir_ / "arrays.h5").weights.count("input_support") == 0);
  m.arrays = {{"a b", Eigen::MatrixXd::Zero(1, 1)}};
  EXPECT_EQ(ErrorMessage([&] { WriteModelFile(dir_ / "bad.h5", m); }),
            "model array name 'a b' is not [A-Za-z0-9_]+");
  EXPECT_FALSE(fs::exists(dir_ / "bad.h5"));
}

TEST_F(ModelFileTest, BadFilesAreRejectedClearly) {
  const fs::path p = dir_ / "model.h5";
  WriteModelFile(p, Sample());
  ModelFile m = ReadModelFile(p);
  EXPECT_EQ(ErrorMessage([&] { m.Weight("gru_fwd/W", 192, 14); }),
            p.string() + ": /weights/gru_fwd/W: has shape 9x2, expected 192x14");
  EXPECT_EQ(ErrorMessage([&] { m.Weight("gru_bwd/W", 9, 2); }),
            p.string() + ": /weights/gru_bwd/W: missing");

  // A valid HDF5 file that is not a dynid model.
  const fs::path foreign = dir_ / "foreign.h5";
  {
    H5Writer w(foreign);
    w.WriteVector("/x", Eigen::Vector3d::Zero());
    w.Close();
  }
  EXPECT_EQ(ErrorMessage([&] { ReadModelFile(foreign); }),
            foreign.string() + ": not a dynid model file (no format = 'dynid-model' attribute)");

  // A newer format.
  const fs::path newer = dir_ / "newer.h5";
  {
    H5Writer w(newer);
    w.SetAttribute("/", "format", std::string("dynid-model"));
    w.SetAttribute("/", "format_version", std::int64_t{99});
    w.Close();
  }
  EXPECT_EQ(
      ErrorMessage([&] { ReadModelFile(newer); }),
      newer.string() + ": model format version 99 is not supported (this dynid reads 1 to 4)");

  // Truncated at every tenth of its length: always a clean error, never a crash.
  for (int tenth = 1; tenth < 10; ++tenth) {
    const fs::path cut = dir_ / ("cut" + std::to_string(tenth) + ".h5");
    fs::copy_file(p, cut);
    fs::resize_file(cut, fs::file_size(p) * tenth / 10);
    std::string msg = ErrorMessage([&] { ReadModelFile(cut); });
    EXPECT_EQ(msg.rfind(cut.string() + ": ", 0), 0u) << msg;
  }
}

// The normalisation kind is parsed once on reading: each spelling comes back as its kind and
// is written back as the same "kind" attribute (files keep their bytes); another is refused
// with the allowed ones.
TEST_F(ModelFileTest, ScalingKindsRoundTripAsTheirAttribute) {
  const std::pair<ScalingKind, std::string> kinds[] = {{ScalingKind::kNone, "none"},
                                                       {ScalingKind::kZScore, "zscore"},
                                                       {ScalingKind::kMinMax01, "minmax01"},
                                                       {ScalingKind::kMinMax11, "minmax11"}};
  for (const auto& [kind, name] : kinds) {
    EXPECT_EQ(ScalingKindToString(kind), name);
    EXPECT_EQ(StringToScalingKind(name), kind);
    const fs::path p = dir_ / (name + ".h5");
    ModelFile m = Sample();
    m.input_scaling.kind = kind;
    if (kind == ScalingKind::kNone) m.input_scaling = {};
    WriteModelFile(p, m);
    EXPECT_EQ(H5Reader(p).StringAttribute("/normalization/inputs", "kind"), name);
    EXPECT_EQ(ReadModelFile(p).input_scaling.kind, kind);
  }
  EXPECT_EQ(ErrorMessage([] { StringToScalingKind("robust"); }),
            "unknown normalization kind 'robust', expected one of: none, zscore, minmax01, "
            "minmax11");
}

TEST_F(ModelFileTest, UnknownScalingKindIsRefusedOnRead) {
  const fs::path p = dir_ / "robust.h5";
  {
    H5Writer w(p);
    w.SetAttribute("/", "format", std::string("dynid-model"));
    w.SetAttribute("/", "format_version", std::int64_t{2});
    w.SetAttribute("/", "kind", std::string("brnn"));
    w.SetAttribute("/", "architecture", std::string("{}"));
    w.SetAttribute("/", "provenance", std::string("{}"));
    w.WriteStrings("/columns/inputs", {"q"});
    w.WriteStrings("/columns/outputs", {"tau"});
    w.CreateGroup("/normalization/inputs");
    w.SetAttribute("/normalization/inputs", "kind", std::string("robust"));
    w.WriteVector("/normalization/inputs/offset", Eigen::VectorXd::Zero(1));
    w.WriteVector("/normalization/inputs/scale", Eigen::VectorXd::Ones(1));
    w.Close();
  }
  EXPECT_EQ(ErrorMessage([&] { ReadModelFile(p); }),
            p.string() +
                ": /normalization/inputs kind: unknown normalization kind 'robust', expected one "
                "of: none, zscore, minmax01, minmax11");
}

TEST_F(ModelFileTest, InconsistentNormalisationIsRefusedOnWrite) {
  ModelFile m = Sample();
  m.input_scaling.scale = Eigen::Vector3d::Ones();
  EXPECT_EQ(ErrorMessage([&] { WriteModelFile(dir_ / "m.h5", m); }),
            "/normalization/inputs normalisation has 2 offsets and 3 scales for 2 columns");
  EXPECT_FALSE(fs::exists(dir_ / "m.h5"));
}

std::string Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool SameModel(const ModelFile& a, const ModelFile& b) {
  if (a.kind != b.kind || a.architecture != b.architecture || a.provenance != b.provenance ||
      a.input_columns != b.input_columns || a.output_columns != b.output_columns ||
      a.input_scaling.kind != b.input_scaling.kind ||
      a.input_scaling.offset != b.input_scaling.offset ||
      a.input_scaling.scale != b.input_scaling.scale ||
      a.output_scaling.kind != b.output_scaling.kind ||
      a.output_scaling.offset != b.output_scaling.offset ||
      a.output_scaling.scale != b.output_scaling.scale || a.weights.size() != b.weights.size()) {
    return false;
  }
  for (const auto& [name, w] : a.weights) {
    auto it = b.weights.find(name);
    if (it == b.weights.end() || it->second.rows() != w.rows() || it->second.cols() != w.cols() ||
        it->second != w) {
      return false;
    }
  }
  return true;
}

// Issue 19: mutated model files were accepted with changed weights. A changed byte anywhere in
// a file dynid wrote is now refused by a checksum (or lands in unused bytes: the same model).
TEST_F(ModelFileTest, EveryDamagedByteIsRefusedOrHarmless) {
  const fs::path p = dir_ / "model.h5";
  WriteModelFile(p, Sample());
  const ModelFile original = ReadModelFile(p);
  const std::string bytes = Bytes(p);
  const fs::path bad = dir_ / "bad.h5";
  int refused = 0, same = 0, changed = 0;
  for (size_t i = 0; i < bytes.size(); i += 31) {  // ~200 of the ~6,300 bytes
    std::string b = bytes;
    b[i] = static_cast<char>(b[i] ^ (1 << (i % 8)));
    std::ofstream(bad, std::ios::binary) << b;
    try {
      const ModelFile m = ReadModelFile(bad);
      (SameModel(m, original) ? same : changed) += 1;
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(bad.string() + ": ", 0), 0u) << e.what();
      ++refused;
    }
  }
  EXPECT_EQ(changed, 0);
  // About 70% of the bytes are checked; the rest is padding and free space.
  EXPECT_GT(refused, (refused + same) / 2) << refused << " refused, " << same << " same";
}

// Format 1 (older dynid: no checksums, variable-length strings) still loads; this file was
// written by dynid train before issue 19 (4-unit BRNN, nid, past = future = 2).
TEST_F(ModelFileTest, OlderFormatStillLoads) {
  const fs::path p = fs::path(DYNID_SOURCE_DIR) / "tests/io/data/model_v1.h5";
  const ModelFile m = ReadModelFile(p);
  EXPECT_EQ(m.kind, "brnn");
  EXPECT_EQ(m.input_columns.size(), 14u);
  EXPECT_EQ(m.input_columns.front(), "ang_left_s0");
  EXPECT_EQ(m.output_columns.back(), "torq_left_w2");
  EXPECT_EQ(m.input_scaling.kind, ScalingKind::kZScore);
  EXPECT_EQ(m.input_scaling.offset.size(), 14);
  EXPECT_EQ(m.architecture["units"], nlohmann::json::array({4}));
  EXPECT_EQ(m.weights.size(), 8u);
}

// The crash of issue 19: a format-1 file whose variable-length string points at the wrong
// global-heap object (a flipped bit; found by the mutation probe) made HDF5 overrun a buffer.
TEST_F(ModelFileTest, DamagedVariableLengthStringIsRefused) {
  const fs::path p = fs::path(DYNID_SOURCE_DIR) / "tests/io/data/model_v1_damaged_heap.h5";
  EXPECT_EQ(ErrorMessage([&] { ReadModelFile(p); }),
            p.string() +
                ": /columns/inputs: damaged string (string 0: object 19 not in the global heap "
                "at 2048)");
}

// Found by the mutation probe (scripts/probe_hdf5.py) in a format-1 file: a group linked into
// itself made the weight walk recurse until the stack overflowed.
TEST_F(ModelFileTest, GroupLinkedIntoItselfIsRefused) {
  const fs::path p = dir_ / "model.h5";
  WriteModelFile(p, Sample());
  {
    const hid_t f = H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    ASSERT_GE(
        H5Lcreate_hard(f, "/weights/gru_fwd", f, "/weights/gru_fwd/loop", H5P_DEFAULT, H5P_DEFAULT),
        0);
    H5Fclose(f);
  }
  std::string object = "/weights/gru_fwd";
  for (int i = 0; i < 8; ++i) object += "/loop";
  EXPECT_EQ(ErrorMessage([&] { ReadModelFile(p); }),
            p.string() + ": " + object + ": weight groups nested more than 8 deep (file damaged?)");
}

// Inputs of the model_file fuzz target (format-1 files, no metadata checksums) on which HDF5
// 1.10.8 itself fails under AddressSanitizer: a SEGV in H5A__close while iterating the
// attributes, and a 2^60-byte allocation for an "on disk image buffer". They are read in a
// forked child first (h5_file.cpp) and refused with one line naming the file.
TEST_F(ModelFileTest, FuzzFoundHdf5FailuresAreRefused) {
  for (const char* name : {"model_v1_fuzz_segv.h5", "model_v1_fuzz_alloc.h5"}) {
    const fs::path p = fs::path(DYNID_SOURCE_DIR) / "tests/io/data" / name;
    const std::string msg = ErrorMessage([&] { ReadModelFile(p); });
    EXPECT_EQ(msg.rfind(p.string() + ": ", 0), 0u) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

// A model_file fuzz input (format 1) whose weight claims 4,160,749,315-byte floats: HDF5 sized
// its conversion buffer by them (a 4 GB malloc, libFuzzer's out-of-memory).
TEST_F(ModelFileTest, FuzzFoundHugeElementIsRefused) {
  const fs::path p = fs::path(DYNID_SOURCE_DIR) / "tests/io/data/model_v1_fuzz_oom.h5";
  EXPECT_EQ(ErrorMessage([&] { ReadModelFile(p); }),
            p.string() + ": /weights/gru_fwd/W: has 4160749315-byte numbers (file damaged?)");
}

// A full disk while writing model.h5: a clear message naming it, no file and no temporary left.
TEST_F(ModelFileTest, FullDiskLeavesNothing) {
  const fs::path p = dir_ / "model.h5";
  std::string msg;
  {
    test_support::FileSizeLimit limit(1024);
    msg = ErrorMessage([&] { WriteModelFile(p, Sample()); });
  }
  EXPECT_EQ(msg, p.string() + ": cannot write: File too large");
  EXPECT_TRUE(fs::is_empty(dir_));
}

}  // namespace
}  // namespace dynid::io
