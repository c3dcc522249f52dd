// Writes the seed corpora of the fuzz targets into OUT/<target>/:
//   text_reader  the first 25 and last 3 lines of each shared Baxter recording, whitespace and
//                comma separated (one ends in the truncated row), after the option byte
//   config       the repository's TOML configurations (experiments/)
//   model_file   a model written by io::WriteModelFile (format 2) and the committed format-1
//                file of older dynid (tests/io/data/model_v1.h5)
//   hdf5_data    cuts of two recordings written by data::WriteHdf5File, and a layout-B file
//                with variable-length string attributes in the oldest HDF5 format (as h5py
//                and older dynid write)
// Usage: dynid_fuzz_seeds OUT SHARED_DIR SOURCE_DIR
#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "dynid/data/hdf5_io.h"
#include "dynid/data/text_io.h"
#include "dynid/io/model_file.h"

namespace fs = std::filesystem;

namespace {

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void Put(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out << bytes;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::string Cut(const std::string& text, bool comma) {
  const std::vector<std::string> lines = Lines(text);
  std::string out;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (i >= 25 && i + 3 < lines.size()) continue;
    std::string l = lines[i];
    if (comma) {
      std::string c;
      bool space = false;
      for (char ch : l) {
        if (ch == ' ' || ch == '\t') {
          space = !c.empty();
        } else {
          if (space) c += ',';
          space = false;
          c += ch;
        }
      }
      l = c;
    }
    out += l + "\n";
  }
  return out;
}

void LegacyLayoutB(const fs::path& p) {
  hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  hid_t g = H5Gcreate2(f, "run", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const char* names[2] = {"q", "qd"};
  const double q[4] = {0.1, 0.2, 0.3, 0.4}, qd[4] = {1, 1, 1, 1};
  const hsize_t n4[1] = {4}, n2[1] = {2};
  hid_t space = H5Screate_simple(1, n4, nullptr);
  for (int j = 0; j < 2; ++j) {
    hid_t d = H5Dcreate2(g, names[j], H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, j == 0 ? q : qd);
    H5Dclose(d);
  }
  hid_t str = H5Tcopy(H5T_C_S1);
  H5Tset_size(str, H5T_VARIABLE);
  hid_t aspace = H5Screate_simple(1, n2, nullptr);
  hid_t a = H5Acreate2(g, "columns", str, aspace, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, str, names);
  const double dt = 0.01;
  hid_t scalar = H5Screate(H5S_SCALAR);
  hid_t adt = H5Acreate2(g, "dt", H5T_NATIVE_DOUBLE, scalar, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(adt, H5T_NATIVE_DOUBLE, &dt);
  H5Aclose(adt);
  H5Sclose(scalar);
  H5Aclose(a);
  H5Sclose(aspace);
  H5Tclose(str);
  H5Sclose(space);
  H5Gclose(g);
  H5Fclose(f);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: dynid_fuzz_seeds OUT SHARED_DIR SOURCE_DIR\n";
    return 2;
  }
  const fs::path out = argv[1], shared = argv[2], source = argv[3];
  for (const char* t : {"text_reader", "config", "model_file", "hdf5_data"}) {
    fs::create_directories(out / t);
  }
  try {
    // text_reader and hdf5_data from the recordings.
    std::vector<fs::path> csvs;
    for (const auto& e : fs::directory_iterator(shared / "datasets/baxter/train")) {
      if (e.path().extension() == ".csv") csvs.push_back(e.path());
    }
    std::sort(csvs.begin(), csvs.end());
    dynid::data::Dataset dataset;
    for (size_t i = 0; i < csvs.size(); ++i) {
      const std::string text = Slurp(csvs[i]);
      const std::string name = csvs[i].stem().string();
      Put(out / "text_reader" / (name + ".txt"), std::string(1, '\0') + Cut(text, false));
      Put(out / "text_reader" / (name + ".csv"), std::string(1, '\x80') + Cut(text, true));
      if (i < 2) {
        dynid::data::ReadOptions o;
        o.on_bad_row = dynid::data::OnBadRow::kSkip;
        dataset.trajectories.push_back(
            dynid::data::ParseText(Cut(text, false), name + ".csv", o, nullptr));
        dataset.trajectories.back().name = name;
        dataset.trajectories.back().dt = 0.01;
      }
    }
    dynid::data::WriteHdf5File((out / "hdf5_data/two_recordings.h5").string(), dataset);
    dataset.trajectories.resize(1);
    dataset.trajectories[0].values.conservativeResize(5, 3);
    dataset.trajectories[0].columns.resize(3);
    dynid::data::WriteHdf5File((out / "hdf5_data/small.h5").string(), dataset);
    LegacyLayoutB(out / "hdf5_data/legacy_layout_b.h5");

    // config from the repository.
    for (const auto& e : fs::recursive_directory_iterator(source / "experiments")) {
      if (e.path().extension() == ".toml") {
        const std::string rel = fs::relative(e.path(), source / "experiments").string();
        std::string flat = rel;
        for (char& c : flat) c = c == '/' ? '_' : c;
        fs::copy_file(e.path(), out / "config" / flat, fs::copy_options::overwrite_existing);
      }
    }

    // model_file: a small BRNN-shaped model and the format-1 file of older dynid.
    dynid::io::ModelFile m;
    m.kind = "brnn";
    m.architecture = {{"units", 2}, {"past", 1}, {"future", 1}, {"configuration", "nid"}};
    m.provenance = {{"seed", 1}};
    m.input_columns = {"ang_left_s0", "vel_left_s0"};
    m.output_columns = {"torq_left_s0"};
    m.input_scaling.kind = dynid::io::ScalingKind::kZScore;
    m.input_scaling.offset = Eigen::Vector2d(0.1, -0.2);
    m.input_scaling.scale = Eigen::Vector2d(1.5, 2.0);
    m.output_scaling.kind = dynid::io::ScalingKind::kNone;
    m.weights["gru_fwd/W"] = Eigen::MatrixXd::Constant(6, 3, 0.25);
    m.weights["gru_fwd/b"] = Eigen::MatrixXd::Constant(6, 1, -0.5);
    m.weights["dense/W"] = Eigen::MatrixXd::Identity(1, 4);
    dynid::io::WriteModelFile(out / "model_file/brnn_v2.h5", m);
    fs::copy_file(source / "tests/io/data/model_v1.h5", out / "model_file/model_v1.h5",
                  fs::copy_options::overwrite_existing);
  } catch (const std::exception& e) {
    std::cerr << "dynid_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
