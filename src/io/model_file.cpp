#include "dynid/io/model_file.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

#include "dynid/core/build_info.h"
#include "dynid/core/enum_names.h"
#include "dynid/core/error.h"
#include "dynid/io/atomic_file.h"

namespace dynid::io {
namespace {

// In the order the error message lists them.
constexpr ScalingKind kScalingKinds[] = {ScalingKind::kNone, ScalingKind::kZScore,
                                         ScalingKind::kMinMax01, ScalingKind::kMinMax11};

// Names of documents and arrays are plain HDF5 object names (no groups, nothing to escape).
void CheckPlainName(const char* what, const std::string& name) {
  const bool plain = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return (std::isalnum(static_cast<unsigned char>(c)) != 0) || c == '_';
  });
  if (!plain) throw Error(fmt::format("{} name '{}' is not [A-Za-z0-9_]+", what, name));
}

void WriteScaling(H5Writer& w, const std::string& group, const ColumnScaling& s, size_t columns) {
  if (s.offset.size() != s.scale.size() ||
      (s.kind != ScalingKind::kNone && static_cast<size_t>(s.offset.size()) != columns)) {
    throw Error(fmt::format("{} normalisation has {} offsets and {} scales for {} columns", group,
                            s.offset.size(), s.scale.size(), columns));
  }
  w.CreateGroup(group);
  w.SetAttribute(group, "kind", std::string(ScalingKindToString(s.kind)));
  w.WriteVector(group + "/offset", s.offset);
  w.WriteVector(group + "/scale", s.scale);
}

// Format 2 files carry Fletcher-32 checksums on every dataset (HDF5 verifies them on read);
// a dataset without one in such a file was not written by dynid.
void RequireChecksum(const H5Reader& r, const std::string& dataset, bool required) {
  if (required && !r.HasChecksum(dataset)) {
    throw Error(fmt::format("{}: {}: no checksum in a format-2 model file (file damaged?)",
                            r.path().string(), dataset));
  }
}

ColumnScaling ReadScaling(const H5Reader& r, const std::string& group, size_t columns,
                          bool checksums) {
  ColumnScaling s;
  RequireChecksum(r, group + "/offset", checksums);
  RequireChecksum(r, group + "/scale", checksums);
  const std::string kind = r.StringAttribute(group, "kind");
  try {
    s.kind = StringToScalingKind(kind);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {} kind: {}", r.path().string(), group, e.what()));
  }
  const Eigen::Index n = s.kind == ScalingKind::kNone ? -1 : static_cast<Eigen::Index>(columns);
  s.offset = r.ReadVector(group + "/offset", n);
  s.scale = r.ReadVector(group + "/scale", s.offset.size());
  for (Eigen::Index i = 0; i < s.scale.size(); ++i) {
    if (!(s.scale(i) > 0.0) || !std::isfinite(s.offset(i))) {
      throw Error(fmt::format("{}: {}/scale: entry {} is {} (must be positive and finite)",
                              r.path().string(), group, i, s.scale(i)));
    }
  }
  return s;
}

// Weight names nest a level or two ("gru_fwd/W"); a damaged file can link a group into itself.
constexpr int kMaxWeightDepth = 8;

void CollectWeights(const H5Reader& r, const std::string& group, const std::string& prefix,
                    bool checksums, std::map<std::string, Eigen::MatrixXd>* out, int depth = 0) {
  if (depth > kMaxWeightDepth) {
    throw Error(fmt::format("{}: {}: weight groups nested more than {} deep (file damaged?)",
                            r.path().string(), group, kMaxWeightDepth));
  }
  for (const std::string& child : r.Children(group)) {
    const std::string object = fmt::format("{}/{}", group, child);
    const std::string name = prefix.empty() ? child : fmt::format("{}/{}", prefix, child);
    if (r.HasAttribute(object, "dynid_group")) {
      CollectWeights(r, object, name, checksums, out, depth + 1);
    } else {
      RequireChecksum(r, object, checksums);
      (*out)[name] = r.ReadMatrix(object);
    }
  }
}

}  // namespace

const char* ScalingKindToString(ScalingKind kind) {
  switch (kind) {
    case ScalingKind::kZScore:
      return "zscore";
    case ScalingKind::kMinMax01:
      return "minmax01";
    case ScalingKind::kMinMax11:
      return "minmax11";
    case ScalingKind::kNone:
      break;
  }
  return "none";
}

ScalingKind StringToScalingKind(std::string_view s) {
  ScalingKind kind = ScalingKind::kNone;
  if (FromName(s, kScalingKinds, ScalingKindToString, &kind)) return kind;
  throw Error(fmt::format("unknown normalization kind '{}', expected one of: {}", s,
                          JoinedNamesOf(kScalingKinds, ScalingKindToString, ", ")));
}

const Eigen::MatrixXd& ModelFile::Weight(const std::string& name, Eigen::Index rows,
                                         Eigen::Index cols) const {
  auto it = weights.find(name);
  const std::string where = path.empty() ? std::string("model") : path.string();
  if (it == weights.end()) throw Error(fmt::format("{}: /weights/{}: missing", where, name));
  if (it->second.rows() != rows || it->second.cols() != cols) {
    throw Error(fmt::format("{}: /weights/{}: has shape {}x{}, expected {}x{}", where, name,
                            it->second.rows(), it->second.cols(), rows, cols));
  }
  return it->second;
}

void WriteModelFile(const std::filesystem::path& path, const ModelFile& model) {
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    H5Writer w(tmp, path);
    w.SetAttribute("/", "format", std::string(kModelFormat));
    w.SetAttribute("/", "format_version",
                   std::int64_t{std::max(model.documents.empty() && model.arrays.empty() ? 2 : 3,
                                         model.format_version)});
    w.SetAttribute("/", "kind", model.kind);
    w.SetAttribute("/", "architecture", model.architecture.dump());
    w.SetAttribute("/", "provenance", model.provenance.dump());
    w.SetAttribute("/", "dynid_version", VersionString());
    w.WriteStrings("/columns/inputs", model.input_columns);
    w.WriteStrings("/columns/outputs", model.output_columns);
    WriteScaling(w, "/normalization/inputs", model.input_scaling, model.input_columns.size());
    WriteScaling(w, "/normalization/outputs", model.output_scaling, model.output_columns.size());
    if (!model.documents.empty()) w.CreateGroup("/documents");
    for (const auto& [name, text] : model.documents) {
      CheckPlainName("model document", name);
      w.WriteStrings("/documents/" + name, {text});
    }
    if (!model.arrays.empty()) w.CreateGroup("/arrays");
    for (const auto& [name, m] : model.arrays) {
      CheckPlainName("model array", name);
      w.WriteMatrix("/arrays/" + name, m, H5Precision::kFloat64);
    }
    w.CreateGroup("/weights");
    for (const auto& [name, m] : model.weights) {
      // Intermediate groups of names like "gru_fwd/W" are marked so the reader can tell them
      // from datasets without guessing.
      size_t slash = 0;
      while ((slash = name.find('/', slash)) != std::string::npos) {
        const std::string group = "/weights/" + name.substr(0, slash);
        w.CreateGroup(group);
        w.SetAttribute(group, "dynid_group", std::int64_t{1});
        ++slash;
      }
      w.WriteMatrix("/weights/" + name, m, model.precision);
    }
    w.Close();
  });
}

ModelFile ReadModelFile(const std::filesystem::path& path) {
  H5Reader r(path);
  const std::string where = path.string();
  if (!r.HasAttribute("/", "format") || r.StringAttribute("/", "format") != kModelFormat) {
    throw Error(fmt::format("{}: not a dynid model file (no format = '{}' attribute)", where,
                            kModelFormat));
  }
  const std::int64_t version = r.IntAttribute("/", "format_version");
  if (version < 1 || version > kModelFormatVersion) {
    throw Error(
        fmt::format("{}: model format version {} is not supported (this dynid reads 1 to {})",
                    where, version, kModelFormatVersion));
  }
  ModelFile m;
  m.path = path;
  m.format_version = static_cast<int>(version);
  m.kind = r.StringAttribute("/", "kind");
  try {
    m.architecture = nlohmann::json::parse(r.StringAttribute("/", "architecture"));
    m.provenance = nlohmann::json::parse(r.StringAttribute("/", "provenance"));
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(
        fmt::format("{}: damaged architecture or provenance attribute: {}", where, e.what()));
  }
  // Version 1 (older dynid) has no checksums and is read as before.
  const bool checksums = version >= 2;
  RequireChecksum(r, "/columns/inputs", checksums);
  RequireChecksum(r, "/columns/outputs", checksums);
  m.input_columns = r.ReadStrings("/columns/inputs");
  m.output_columns = r.ReadStrings("/columns/outputs");
  m.input_scaling = ReadScaling(r, "/normalization/inputs", m.input_columns.size(), checksums);
  m.output_scaling = ReadScaling(r, "/normalization/outputs", m.output_columns.size(), checksums);
  CollectWeights(r, "/weights", "", checksums, &m.weights);
  if (version >= 3 && r.Exists("/documents")) {
    for (const std::string& name : r.Children("/documents")) {
      const std::string object = "/documents/" + name;
      RequireChecksum(r, object, checksums);
      const std::vector<std::string> text = r.ReadStrings(object);
      if (text.size() != 1) {
        throw Error(fmt::format("{}: {}: expected one text, found {}", where, object, text.size()));
      }
      m.documents[name] = text.front();
    }
  }
  if (version >= 3 && r.Exists("/arrays")) {
    for (const std::string& name : r.Children("/arrays")) {
      const std::string object = "/arrays/" + name;
      RequireChecksum(r, object, checksums);
      m.arrays[name] = r.ReadMatrix(object);
    }
  }
  return m;
}

}  // namespace dynid::io
