// dynid's model file: one HDF5 file holding everything needed to run a trained model
// (architecture, named weights, normalisation, column names) and how it was made
// (provenance). The layout is documented in docs/model-format.md; h5py reads it directly.
#ifndef DYNID_IO_MODEL_FILE_H_
#define DYNID_IO_MODEL_FILE_H_

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "dynid/io/h5_file.h"

namespace dynid::io {

inline constexpr const char* kModelFormat = "dynid-model";
// 4: version 3 whose [physics] part reads the kinematics later than the torques
//    (kinematics_delay ≠ 0 in the architecture); written only by such models, so that an older
//    dynid refuses them instead of computing τ_RBD without the delay.
// 3: version 2 with /documents (texts the model computes with: a [physics] model's URDF and
//    parameter file); written only by models that have documents, so that an older dynid
//    refuses such a model instead of running it without its rigid-body part.
// 2: checksummed (newest HDF5 format, Fletcher-32 datasets, fixed-length strings; h5_file.h).
// 1 (no checksums) is still read.
inline constexpr int kModelFormatVersion = 4;

// Affine normalisation of columns: normalised = (x − offset) / scale, per column. z-score has
// offset = mean, scale = std; min–max to [0, 1] offset = min, scale = max − min; to [−1, 1]
// offset = (max + min)/2, scale = (max − min)/2; "none" offset 0, scale 1.
// The kinds are io's own (io may not use data, whose data::NormalizerKind names the fitted
// three); the file's "kind" attribute spells them as ScalingKindToString does.
enum class ScalingKind { kNone, kZScore, kMinMax01, kMinMax11 };
const char* ScalingKindToString(ScalingKind kind);  // "none", "zscore", "minmax01", "minmax11"
// Throws dynid::Error "unknown normalization kind 'x', expected one of: none, zscore, ...".
ScalingKind StringToScalingKind(std::string_view s);

struct ColumnScaling {
  ScalingKind kind = ScalingKind::kNone;
  Eigen::VectorXd offset;
  Eigen::VectorXd scale;
};

struct ModelFile {
  std::string kind;                         // model kind: "brnn", "mlp", "ols", ...
  nlohmann::json architecture;              // hyper-parameters the kind needs to rebuild
  std::vector<std::string> input_columns;   // dataset column names, in model input order
  std::vector<std::string> output_columns;  // dataset column names of the targets
  ColumnScaling input_scaling;
  ColumnScaling output_scaling;
  std::map<std::string, Eigen::MatrixXd> weights;  // name ("gru_fwd/W") → matrix
  H5Precision precision = H5Precision::kFloat32;   // storage type of the weights
  // Texts the model needs to run (name → contents; names are [A-Za-z0-9_]), in /documents.
  std::map<std::string, std::string> documents;
  // Data the model computes with besides its weights (name → matrix; names are [A-Za-z0-9_]),
  // in /arrays as float64: an ESID model's input support (train/input_support.h). Read from
  // version 3 on; an older dynid ignores them (they only serve options it does not have).
  std::map<std::string, Eigen::MatrixXd> arrays;
  // The format version to write: 0 for the lowest that holds the contents (2, or 3 with
  // documents); a model whose meaning needs a newer reader sets it (4: see above).
  int format_version = 0;
  nlohmann::json provenance;   // dynid version, config, seed, data files, metrics, time
  std::filesystem::path path;  // where it was read from (empty for a new one)

  // The weight called `name`, which must have the given shape; throws dynid::Error
  // "<path>: /weights/<name>: has shape RxC, expected RxC" or ": missing".
  const Eigen::MatrixXd& Weight(const std::string& name, Eigen::Index rows,
                                Eigen::Index cols) const;
};

// Writes `model` to `path` atomically (temporary file, then rename).
void WriteModelFile(const std::filesystem::path& path, const ModelFile& model);

// Reads and validates a model file: a foreign, truncated or newer-format file, a missing
// object or inconsistent column/normalisation sizes throw dynid::Error naming the file.
ModelFile ReadModelFile(const std::filesystem::path& path);

}  // namespace dynid::io

#endif  // DYNID_IO_MODEL_FILE_H_
