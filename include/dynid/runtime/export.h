// `dynid export`: a trained model (model.h5) as plain data (runtime/model_data.h) and as the
// three formats controllers use (docs/export.md): a self-contained C99 header, a C++ header for
// the header-only runtime (runtime/models.h), and JSON. Unlike the rest of runtime/, this part
// is compiled into the dynid library (it reads HDF5 model files).
#ifndef DYNID_RUNTIME_EXPORT_H_
#define DYNID_RUNTIME_EXPORT_H_

#include <filesystem>
#include <string>

#include "dynid/runtime/model_data.h"
#include "dynid/train/model_store.h"

namespace dynid::runtime {

enum class ExportFormat { kC, kCpp, kJson };
const char* ExportFormatToString(ExportFormat format);  // "c", "cpp", "json"
bool StringToExportFormat(const std::string& name, ExportFormat* format);

struct ExportOptions {
  ExportFormat format = ExportFormat::kJson;
  // Prefix of every C symbol (NAME_step, NAME_state, ...) and the C++ namespace: a C
  // identifier.
  std::string name = "dynid_model";

  bool IsValid(std::string* error) const;
};

// The model as plain data. Throws dynid::Error for a model the runtime cannot stream (an ESID
// model whose target sample lies outside its window).
ModelData ToModelData(const train::TrainedModel& model);
// Reads a model file (train::LoadTrainedModel) and converts it.
ModelData LoadModelData(const std::filesystem::path& model_file);

// The exported text in `options.format`.
std::string ExportText(const ModelData& model, const ExportOptions& options);
// JSON text (format "dynid-runtime-model", runtime/json.h reads it back).
std::string ToJson(const ModelData& model);

struct ExportSummary {
  // A [physics] model: how it computed the τ_RBD inputs that the exported code takes (the
  // parameters, the q̈ estimate, a kinematics delay), for the controller to compute the same;
  // empty for other models.
  std::string rigid_body;
};

// Loads `model_file`, exports it and writes `out` atomically.
ExportSummary ExportModelFile(const std::filesystem::path& model_file,
                              const std::filesystem::path& out, const ExportOptions& options);

}  // namespace dynid::runtime

#endif  // DYNID_RUNTIME_EXPORT_H_
