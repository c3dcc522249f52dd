// Implemented on HDF5's C API: its error codes map directly onto dynid::Error messages, and
// the automatic error-stack printing can be silenced per call.
#include "dynid/io/h5_file.h"

#include <fmt/format.h>
#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <mutex>

#include "dynid/core/error.h"

namespace dynid::io {
namespace {

// HDF5 prints its error stack to stderr by default; dynid reports its own one-line errors.
void SilenceHdf5() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

// Owns an hid_t and closes it with the matching H5*close.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      Reset();
      id_ = o.id_;
      close_ = o.close_;
      o.id_ = -1;
    }
    return *this;
  }
  ~Handle() { Reset(); }
  void Reset() {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
    id_ = -1;
  }
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// Splits "/a/b/c" into ["a", "b", "c"].
std::vector<std::string> SplitPath(const std::string& path) {
  std::vector<std::string> parts;
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    if (end > start) parts.push_back(path.substr(start, end - start));
    start = end + 1;
  }
  return parts;
}

bool LinkExists(hid_t file, const std::string& path) {
  if (path == "/" || path.empty()) return true;
  std::string prefix;
  for (const std::string& part : SplitPath(path)) {
    prefix += "/" + part;
    if (H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return true;
}

Handle StringType() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.get(), H5T_VARIABLE);
  H5Tset_cset(t.get(), H5T_CSET_UTF8);
  return t;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
struct H5Writer::Impl {
  std::filesystem::path path;
  Handle file;

  [[noreturn]] void Fail(const std::string& object, const std::string& what) const {
    throw Error(fmt::format("{}: {}: {}", path.string(), object, what));
  }

  void EnsureGroup(const std::string& group) {
    std::string prefix;
    for (const std::string& part : SplitPath(group)) {
      prefix += "/" + part;
      if (H5Lexists(file.get(), prefix.c_str(), H5P_DEFAULT) > 0) continue;
      Handle g(H5Gcreate2(file.get(), prefix.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
               H5Gclose);
      if (!g.valid()) Fail(prefix, "cannot create group");
    }
  }

  void EnsureParent(const std::string& dataset) {
    size_t slash = dataset.rfind('/');
    if (slash != std::string::npos && slash > 0) EnsureGroup(dataset.substr(0, slash));
    if (LinkExists(file.get(), dataset)) Fail(dataset, "already written");
  }

  void WriteAttribute(const std::string& object, const std::string& name, hid_t type,
                      const void* data) {
    if (!LinkExists(file.get(), object)) EnsureGroup(object);
    Handle obj(H5Oopen(file.get(), object.c_str(), H5P_DEFAULT), H5Oclose);
    if (!obj.valid()) Fail(object, "cannot open");
    if (H5Aexists(obj.get(), name.c_str()) > 0) H5Adelete(obj.get(), name.c_str());
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle attr(H5Acreate2(obj.get(), name.c_str(), type, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose);
    if (!attr.valid() || H5Awrite(attr.get(), type, data) < 0) {
      Fail(object, fmt::format("cannot write attribute '{}'", name));
    }
  }

  void WriteDense(const std::string& dataset, const double* row_major, hsize_t rank,
                  const hsize_t* dims, H5Precision precision) {
    EnsureParent(dataset);
    Handle space(H5Screate_simple(static_cast<int>(rank), dims, nullptr), H5Sclose);
    hid_t file_type = precision == H5Precision::kFloat32 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE;
    Handle ds(H5Dcreate2(file.get(), dataset.c_str(), file_type, space.get(), H5P_DEFAULT,
                         H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose);
    if (!ds.valid() ||
        H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, row_major) < 0) {
      Fail(dataset, "cannot write dataset");
    }
  }
};

H5Writer::H5Writer(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  SilenceHdf5();
  impl_->path = path;
  impl_->file = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!impl_->file.valid()) throw Error(fmt::format("{}: cannot create HDF5 file", path.string()));
}

H5Writer::~H5Writer() = default;

void H5Writer::Close() {
  if (impl_->file.valid() && H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL) < 0) {
    throw Error(fmt::format("{}: cannot flush HDF5 file", impl_->path.string()));
  }
  impl_->file.Reset();
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name,
                            const std::string& value) {
  Handle type = StringType();
  const char* data = value.c_str();
  impl_->WriteAttribute(object, name, type.get(), &data);
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name, double value) {
  impl_->WriteAttribute(object, name, H5T_NATIVE_DOUBLE, &value);
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name,
                            std::int64_t value) {
  impl_->WriteAttribute(object, name, H5T_NATIVE_INT64, &value);
}

void H5Writer::CreateGroup(const std::string& group) { impl_->EnsureGroup(group); }

void H5Writer::WriteMatrix(const std::string& dataset, const Eigen::MatrixXd& m,
                           H5Precision precision) {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMajor rm = m;
  const hsize_t dims[2] = {static_cast<hsize_t>(m.rows()), static_cast<hsize_t>(m.cols())};
  impl_->WriteDense(dataset, rm.data(), 2, dims, precision);
}

void H5Writer::WriteVector(const std::string& dataset, const Eigen::VectorXd& v,
                           H5Precision precision) {
  const hsize_t dims[1] = {static_cast<hsize_t>(v.size())};
  impl_->WriteDense(dataset, v.data(), 1, dims, precision);
}

void H5Writer::WriteStrings(const std::string& dataset, const std::vector<std::string>& values) {
  impl_->EnsureParent(dataset);
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& s : values) ptrs.push_back(s.c_str());
  const hsize_t dims[1] = {static_cast<hsize_t>(values.size())};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  Handle type = StringType();
  Handle ds(H5Dcreate2(impl_->file.get(), dataset.c_str(), type.get(), space.get(), H5P_DEFAULT,
                       H5P_DEFAULT, H5P_DEFAULT),
            H5Dclose);
  if (!ds.valid() || (!values.empty() && H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL,
                                                  H5P_DEFAULT, ptrs.data()) < 0)) {
    impl_->Fail(dataset, "cannot write strings");
  }
}

// ---------------------------------------------------------------------------------------------
struct H5Reader::Impl {
  std::filesystem::path path;
  Handle file;

  [[noreturn]] void Fail(const std::string& object, const std::string& what) const {
    throw Error(fmt::format("{}: {}: {}", path.string(), object, what));
  }

  Handle OpenObject(const std::string& object) const {
    if (!LinkExists(file.get(), object)) Fail(object, "missing");
    Handle obj(H5Oopen(file.get(), object.c_str(), H5P_DEFAULT), H5Oclose);
    if (!obj.valid()) Fail(object, "cannot open (file damaged?)");
    return obj;
  }

  Handle OpenDataset(const std::string& dataset) const {
    if (!LinkExists(file.get(), dataset)) Fail(dataset, "missing");
    H5O_info_t info;
    if (H5Oget_info_by_name2(file.get(), dataset.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0 ||
        info.type != H5O_TYPE_DATASET) {
      Fail(dataset, "is not a dataset");
    }
    Handle ds(H5Dopen2(file.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) Fail(dataset, "cannot open (file damaged?)");
    return ds;
  }

  Handle OpenAttribute(const std::string& object, const std::string& name, H5T_class_t cls,
                       const char* kind) const {
    Handle obj = OpenObject(object);
    if (H5Aexists(obj.get(), name.c_str()) <= 0) {
      Fail(object, fmt::format("attribute '{}' missing", name));
    }
    Handle attr(H5Aopen(obj.get(), name.c_str(), H5P_DEFAULT), H5Aclose);
    if (!attr.valid()) Fail(object, fmt::format("cannot open attribute '{}'", name));
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    if (H5Tget_class(type.get()) != cls || H5Sget_simple_extent_npoints(space.get()) != 1) {
      Fail(object, fmt::format("attribute '{}' is not a {}", name, kind));
    }
    return attr;
  }

  // Dataset dimensions, checking the element class is floating point and the rank ≤ 2.
  std::vector<hsize_t> FloatShape(hid_t ds, const std::string& dataset) const {
    Handle type(H5Dget_type(ds), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_FLOAT) Fail(dataset, "is not a floating-point dataset");
    Handle space(H5Dget_space(ds), H5Sclose);
    int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0 || rank > 2) Fail(dataset, fmt::format("has rank {}, expected 1 or 2", rank));
    std::vector<hsize_t> dims(static_cast<size_t>(rank));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    return dims;
  }
};

H5Reader::H5Reader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  SilenceHdf5();
  impl_->path = path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error(fmt::format("{}: no such file", path.string()));
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw Error(fmt::format("{}: not a readable HDF5 file (foreign or truncated)", path.string()));
  }
  impl_->file = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!impl_->file.valid()) {
    throw Error(fmt::format("{}: not a readable HDF5 file (foreign or truncated)", path.string()));
  }
}

H5Reader::~H5Reader() = default;

const std::filesystem::path& H5Reader::path() const { return impl_->path; }

bool H5Reader::Exists(const std::string& object) const {
  return LinkExists(impl_->file.get(), object);
}

bool H5Reader::HasAttribute(const std::string& object, const std::string& name) const {
  if (!Exists(object)) return false;
  Handle obj(H5Oopen(impl_->file.get(), object.c_str(), H5P_DEFAULT), H5Oclose);
  return obj.valid() && H5Aexists(obj.get(), name.c_str()) > 0;
}

std::string H5Reader::StringAttribute(const std::string& object, const std::string& name) const {
  Handle attr = impl_->OpenAttribute(object, name, H5T_STRING, "string");
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tis_variable_str(type.get()) > 0) {
    Handle mem = StringType();
    char* value = nullptr;
    if (H5Aread(attr.get(), mem.get(), &value) < 0 || value == nullptr) {
      impl_->Fail(object, fmt::format("cannot read attribute '{}'", name));
    }
    std::string out(value);
    H5free_memory(value);
    return out;
  }
  // Fixed-length string (as written by some other tools).
  size_t size = H5Tget_size(type.get());
  std::string out(size, '\0');
  Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), size);
  if (H5Aread(attr.get(), mem.get(), out.data()) < 0) {
    impl_->Fail(object, fmt::format("cannot read attribute '{}'", name));
  }
  out.resize(std::strlen(out.c_str()));
  return out;
}

double H5Reader::DoubleAttribute(const std::string& object, const std::string& name) const {
  Handle attr = impl_->OpenAttribute(object, name, H5T_FLOAT, "number");
  double v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) < 0) {
    impl_->Fail(object, fmt::format("cannot read attribute '{}'", name));
  }
  return v;
}

std::int64_t H5Reader::IntAttribute(const std::string& object, const std::string& name) const {
  Handle attr = impl_->OpenAttribute(object, name, H5T_INTEGER, "integer");
  std::int64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &v) < 0) {
    impl_->Fail(object, fmt::format("cannot read attribute '{}'", name));
  }
  return v;
}

Eigen::MatrixXd H5Reader::ReadMatrix(const std::string& dataset, Eigen::Index rows,
                                     Eigen::Index cols) const {
  Handle ds = impl_->OpenDataset(dataset);
  std::vector<hsize_t> dims = impl_->FloatShape(ds.get(), dataset);
  if (dims.size() != 2) impl_->Fail(dataset, fmt::format("has rank {}, expected 2", dims.size()));
  const auto r = static_cast<Eigen::Index>(dims[0]);
  const auto c = static_cast<Eigen::Index>(dims[1]);
  if ((rows >= 0 && r != rows) || (cols >= 0 && c != cols)) {
    impl_->Fail(dataset, fmt::format("has shape {}x{}, expected {}x{}", r, c,
                                     rows >= 0 ? std::to_string(rows) : "*",
                                     cols >= 0 ? std::to_string(cols) : "*"));
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm(r, c);
  if (r * c > 0 &&
      H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rm.data()) < 0) {
    impl_->Fail(dataset, "cannot read (file damaged?)");
  }
  return rm;
}

Eigen::VectorXd H5Reader::ReadVector(const std::string& dataset, Eigen::Index size) const {
  Handle ds = impl_->OpenDataset(dataset);
  std::vector<hsize_t> dims = impl_->FloatShape(ds.get(), dataset);
  if (dims.size() == 2 && dims[1] != 1) {
    impl_->Fail(dataset, fmt::format("has shape {}x{}, expected a vector", dims[0], dims[1]));
  }
  const auto n = static_cast<Eigen::Index>(dims.empty() ? 1 : dims[0]);
  if (size >= 0 && n != size) {
    impl_->Fail(dataset, fmt::format("has {} entries, expected {}", n, size));
  }
  Eigen::VectorXd v(n);
  if (n > 0 && H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
    impl_->Fail(dataset, "cannot read (file damaged?)");
  }
  return v;
}

std::vector<std::string> H5Reader::ReadStrings(const std::string& dataset) const {
  Handle ds = impl_->OpenDataset(dataset);
  Handle type(H5Dget_type(ds.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING) impl_->Fail(dataset, "is not a string dataset");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  if (H5Sget_simple_extent_ndims(space.get()) != 1) impl_->Fail(dataset, "expected rank 1");
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space.get(), &n, nullptr);
  std::vector<std::string> out;
  out.reserve(n);
  if (n == 0) return out;
  if (H5Tis_variable_str(type.get()) > 0) {
    std::vector<char*> ptrs(n, nullptr);
    Handle mem = StringType();
    if (H5Dread(ds.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0) {
      impl_->Fail(dataset, "cannot read (file damaged?)");
    }
    for (char* p : ptrs) out.emplace_back(p != nullptr ? p : "");
    H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, ptrs.data());
  } else {
    size_t size = H5Tget_size(type.get());
    std::vector<char> buf(n * size + 1, '\0');
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), size);
    if (H5Dread(ds.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0) {
      impl_->Fail(dataset, "cannot read (file damaged?)");
    }
    for (hsize_t i = 0; i < n; ++i) {
      const char* s = buf.data() + i * size;
      out.emplace_back(s, strnlen(s, size));
    }
  }
  return out;
}

std::vector<std::string> H5Reader::Children(const std::string& group) const {
  Handle g(H5Gopen2(impl_->file.get(), group.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) impl_->Fail(group, "missing or not a group");
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    return 0;
  };
  H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names);
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace dynid::io
