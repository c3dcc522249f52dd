// Implemented on HDF5's C API: every return value is checked, failures become dynid::Error
// with the deepest message of HDF5's error stack folded in, and the automatic error-stack
// printing is off.
#include "dynid/io/h5_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <hdf5.h>
#include <poll.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>

#include "dynid/core/error.h"
#include "io/h5_vlen.h"

// Provided by the sanitizer runtimes when built with them (the child of the sandbox below
// clears libFuzzer's death callback); null otherwise.
// A reserved identifier: the sanitizer runtime's own API, declared under its own name.
// NOLINTNEXTLINE(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp)
extern "C" void __sanitizer_set_death_callback(void (*)()) __attribute__((weak));

namespace dynid::io {
namespace {

// HDF5 prints its error stack to stderr by default; dynid reports its own one-line errors.
void SilenceHdf5() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

// The deepest entry of HDF5's error stack (the origin of the failure), "" if none.
std::string Hdf5Reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        if (e != nullptr && e->desc != nullptr && e->desc[0] != '\0') {
          *static_cast<std::string*>(data) = e->desc;
        }
        return 0;
      },
      &reason);
  H5Eclear2(H5E_DEFAULT);
  return reason;
}

// "what (HDF5: reason)", or "damaged (checksum mismatch)" when a checksum failed.
std::string WithReason(const std::string& what) {
  const std::string reason = Hdf5Reason();
  std::string lower = reason;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.find("checksum") != std::string::npos) return "damaged (checksum mismatch)";
  if (reason.empty()) return what;
  return fmt::format("{} (HDF5: {})", what, reason);
}

// Chunks of at most 1 MiB: HDF5's default chunk cache, and small enough to checksum quickly.
constexpr hsize_t kChunkBytes = hsize_t{1} << 20;
// Largest string read: far above any dynid attribute, far below memory trouble.
constexpr hsize_t kMaxStringBytes = hsize_t{1} << 28;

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

// True if every component of `path` is a hard link: soft and external links (which could
// point into other files) are never followed.
bool LinkExists(hid_t file, const std::string& path) {
  if (path == "/" || path.empty()) return true;
  std::string prefix;
  for (const std::string& part : SplitPath(path)) {
    prefix += "/" + part;
    if (H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    H5L_info_t info;
    if (H5Lget_info(file, prefix.c_str(), &info, H5P_DEFAULT) < 0 || info.type != H5L_TYPE_HARD) {
      return false;
    }
  }
  return true;
}

Handle VariableStringType() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.get(), H5T_VARIABLE);
  H5Tset_cset(t.get(), H5T_CSET_UTF8);
  return t;
}

// Fixed-length UTF-8 strings padded with NULs (not terminated: a value may fill its width, as
// h5py writes them).
Handle FixedStringType(size_t width) {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  if (!t.valid() || H5Tset_size(t.get(), std::max<size_t>(width, 1)) < 0 ||
      H5Tset_strpad(t.get(), H5T_STR_NULLPAD) < 0 || H5Tset_cset(t.get(), H5T_CSET_UTF8) < 0) {
    throw Error("HDF5: cannot make a string type");
  }
  return t;
}

// Values packed at a common width (the longest, at least 1).
std::vector<char> PackStrings(const std::vector<std::string>& values, size_t* width) {
  *width = 1;
  for (const std::string& v : values) *width = std::max(*width, v.size());
  std::vector<char> buf(values.size() * *width, '\0');
  for (size_t i = 0; i < values.size(); ++i) {
    std::memcpy(buf.data() + i * *width, values[i].data(), values[i].size());
  }
  return buf;
}

// Chunked, Fletcher-32 dataset creation properties for `rank` dims (contiguous when empty:
// HDF5 chunks cannot be 0 long, and there are no bytes to protect).
Handle ChecksummedLayout(int rank, const hsize_t* dims, size_t element_bytes) {
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  hsize_t points = 1;
  for (int i = 0; i < rank; ++i) points *= dims[i];
  if (!dcpl.valid()) throw Error("HDF5: cannot create dataset properties");
  if (points == 0) return dcpl;
  hsize_t chunk[2] = {1, 1};
  const hsize_t per_chunk = std::max<hsize_t>(1, kChunkBytes / std::max<size_t>(element_bytes, 1));
  if (rank == 1) {
    chunk[0] = std::min(dims[0], per_chunk);
  } else {
    chunk[1] = std::min(dims[1], per_chunk);
    chunk[0] = std::min(dims[0], std::max<hsize_t>(1, per_chunk / chunk[1]));
  }
  if (H5Pset_chunk(dcpl.get(), rank, chunk) < 0 || H5Pset_fletcher32(dcpl.get()) < 0) {
    throw Error("HDF5: cannot set the checksum filter");
  }
  return dcpl;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The memory of HDF5's core driver, taken over when it closes the file: H5Fget_file_image of an
// open file in the newest format has a superblock whose checksum no longer matches (HDF5
// 1.10.8), while the buffer the driver frees at close is the finished file.
struct CoreImage {
  void* mem = nullptr;
  size_t size = 0;
  std::vector<char> closed;  // the image at close
  bool complete = false;

  static void* Malloc(size_t size, H5FD_file_image_op_t /*op*/, void* udata) {
    auto* self = static_cast<CoreImage*>(udata);
    self->mem = std::malloc(size);
    self->size = self->mem != nullptr ? size : 0;
    return self->mem;
  }
  static void* Memcpy(void* dest, const void* src, size_t size, H5FD_file_image_op_t /*op*/,
                      void* /*udata*/) {
    return std::memcpy(dest, src, size);
  }
  static void* Realloc(void* ptr, size_t size, H5FD_file_image_op_t /*op*/, void* udata) {
    auto* self = static_cast<CoreImage*>(udata);
    void* grown = std::realloc(ptr, size);
    if (grown != nullptr) {
      self->mem = grown;
      self->size = size;
    }
    return grown;
  }
  static herr_t Free(void* ptr, H5FD_file_image_op_t op, void* udata) {
    auto* self = static_cast<CoreImage*>(udata);
    if (ptr != nullptr && ptr == self->mem && op == H5FD_FILE_IMAGE_OP_FILE_CLOSE) {
      const char* bytes = static_cast<const char*>(ptr);
      self->closed.assign(bytes, bytes + self->size);
      self->complete = true;
    }
    if (ptr == self->mem) {
      self->mem = nullptr;
      self->size = 0;
    }
    std::free(ptr);
    return 0;
  }
  static void* CopyUdata(void* udata) { return udata; }
  static herr_t FreeUdata(void* /*udata*/) { return 0; }
};

struct H5Writer::Impl {
  std::filesystem::path path;  // where Close() writes
  std::filesystem::path name;  // named in messages
  CoreImage image;             // declared before `file`: outlives it
  Handle file;                 // in memory (core driver, no backing store)

  [[noreturn]] void Fail(const std::string& object, const std::string& what) const {
    throw Error(fmt::format("{}: {}: {}", name.string(), object, WithReason(what)));
  }

  void EnsureGroup(const std::string& group) const {
    std::string prefix;
    for (const std::string& part : SplitPath(group)) {
      prefix += "/" + part;
      if (H5Lexists(file.get(), prefix.c_str(), H5P_DEFAULT) > 0) continue;
      Handle g(H5Gcreate2(file.get(), prefix.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
               H5Gclose);
      if (!g.valid()) Fail(prefix, "cannot create group");
    }
  }

  // Not const: it writes groups into the file (through the handle, which the check cannot see).
  // NOLINTNEXTLINE(readability-make-member-function-const)
  void EnsureParent(const std::string& dataset) {
    size_t slash = dataset.rfind('/');
    if (slash != std::string::npos && slash > 0) EnsureGroup(dataset.substr(0, slash));
    if (LinkExists(file.get(), dataset)) Fail(dataset, "already written");
  }

  // Not const: it writes the attribute into the file.
  // NOLINTNEXTLINE(readability-make-member-function-const)
  void WriteAttribute(const std::string& object, const std::string& attr_name, hid_t type,
                      hid_t space, const void* data) {
    if (!LinkExists(file.get(), object)) EnsureGroup(object);
    Handle obj(H5Oopen(file.get(), object.c_str(), H5P_DEFAULT), H5Oclose);
    if (!obj.valid()) Fail(object, "cannot open");
    if (H5Aexists(obj.get(), attr_name.c_str()) > 0 &&
        H5Adelete(obj.get(), attr_name.c_str()) < 0) {
      Fail(object, fmt::format("cannot replace attribute '{}'", attr_name));
    }
    Handle attr(H5Acreate2(obj.get(), attr_name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose);
    if (!attr.valid() || H5Awrite(attr.get(), type, data) < 0) {
      Fail(object, fmt::format("cannot write attribute '{}'", attr_name));
    }
  }

  void WriteScalarAttribute(const std::string& object, const std::string& attr_name, hid_t type,
                            const void* data) {
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    WriteAttribute(object, attr_name, type, space.get(), data);
  }

  void WriteDataset(const std::string& dataset, hid_t file_type, hid_t mem_type, int rank,
                    const hsize_t* dims, const void* data, const char* what) {
    EnsureParent(dataset);
    Handle space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
    Handle dcpl = ChecksummedLayout(rank, dims, H5Tget_size(file_type));
    Handle ds(H5Dcreate2(file.get(), dataset.c_str(), file_type, space.get(), H5P_DEFAULT,
                         dcpl.get(), H5P_DEFAULT),
              H5Dclose);
    hsize_t points = 1;
    for (int i = 0; i < rank; ++i) points *= dims[i];
    if (!ds.valid() ||
        (points > 0 && H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)) {
      Fail(dataset, what);
    }
  }

  void WriteDense(const std::string& dataset, const double* row_major, int rank,
                  const hsize_t* dims, H5Precision precision) {
    hid_t file_type = precision == H5Precision::kFloat32 ? H5T_IEEE_F32LE : H5T_IEEE_F64LE;
    WriteDataset(dataset, file_type, H5T_NATIVE_DOUBLE, rank, dims, row_major,
                 "cannot write dataset");
  }
};

H5Writer::H5Writer(const std::filesystem::path& path, const std::filesystem::path& name)
    : impl_(std::make_unique<Impl>()) {
  SilenceHdf5();
  impl_->path = path;
  impl_->name = name.empty() ? path : name;
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5FD_file_image_callbacks_t callbacks = {
      &CoreImage::Malloc,    &CoreImage::Memcpy,    &CoreImage::Realloc, &CoreImage::Free,
      &CoreImage::CopyUdata, &CoreImage::FreeUdata, &impl_->image};
  if (!fapl.valid() || H5Pset_file_image_callbacks(fapl.get(), &callbacks) < 0 ||
      H5Pset_fapl_core(fapl.get(), 1 << 12, false) < 0 ||
      H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST) < 0) {
    throw Error(fmt::format("{}: cannot create HDF5 file: {}", impl_->name.string(),
                            WithReason("file access properties")));
  }
  impl_->file = Handle(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  if (!impl_->file.valid()) {
    throw Error(fmt::format("{}: {}", impl_->name.string(), WithReason("cannot create HDF5 file")));
  }
}

H5Writer::~H5Writer() = default;

void H5Writer::Close() {
  if (!impl_->file.valid()) return;
  const std::string name = impl_->name.string();
  if (H5Fflush(impl_->file.get(), H5F_SCOPE_GLOBAL) < 0) {
    throw Error(fmt::format("{}: {}", name, WithReason("cannot flush HDF5 file")));
  }
  const herr_t closed = H5Fclose(impl_->file.get());
  impl_->file = Handle();
  if (closed < 0 || !impl_->image.complete) {
    throw Error(fmt::format("{}: {}", name, WithReason("cannot close the HDF5 file")));
  }
  // The driver's buffer grows in 4 KiB steps: cut it at the end-of-file address of the
  // superblock (version 2 or 3, as written here: 8-byte signature, 4 bytes of version and
  // sizes, base, extension and end-of-file addresses), so nothing but the file is written.
  std::vector<char>& image = impl_->image.closed;
  std::uint64_t end = 0;
  if (image.size() >= 48 && (image[8] == 2 || image[8] == 3) && image[9] == 8) {
    for (int i = 7; i >= 0; --i) end = (end << 8) | static_cast<unsigned char>(image[28 + i]);
  }
  if (end == 0 || end > image.size()) {
    throw Error(fmt::format("{}: cannot close the HDF5 file (unexpected superblock)", name));
  }
  image.resize(end);
  // Plain checked writes: ENOSPC, EDQUOT, EFBIG or EIO end up here as one line.
  const int fd = ::open(impl_->path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(fmt::format("{}: cannot write: {}", name, ErrnoMessage(errno)));
  size_t done = 0;
  int error = 0;
  while (done < image.size()) {
    const ssize_t n = ::write(fd, image.data() + done, image.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = n < 0 ? errno : ENOSPC;
      break;
    }
    done += static_cast<size_t>(n);
  }
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) {
    ::unlink(impl_->path.c_str());
    throw Error(fmt::format("{}: cannot write: {}", name, ErrnoMessage(error)));
  }
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name,
                            const std::string& value) {
  Handle type = FixedStringType(value.size());
  std::string padded = value;
  padded.resize(std::max<size_t>(value.size(), 1), '\0');
  impl_->WriteScalarAttribute(object, name, type.get(), padded.data());
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name, double value) {
  impl_->WriteScalarAttribute(object, name, H5T_NATIVE_DOUBLE, &value);
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name,
                            std::int64_t value) {
  impl_->WriteScalarAttribute(object, name, H5T_NATIVE_INT64, &value);
}

void H5Writer::SetAttribute(const std::string& object, const std::string& name,
                            const std::vector<std::string>& values) {
  size_t width = 1;
  const std::vector<char> buf = PackStrings(values, &width);
  Handle type = FixedStringType(width);
  const hsize_t dims[1] = {static_cast<hsize_t>(values.size())};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  impl_->WriteAttribute(object, name, type.get(), space.get(), buf.data());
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
  size_t width = 1;
  const std::vector<char> buf = PackStrings(values, &width);
  Handle type = FixedStringType(width);
  const hsize_t dims[1] = {static_cast<hsize_t>(values.size())};
  impl_->WriteDataset(dataset, type.get(), type.get(), 1, dims, buf.data(), "cannot write strings");
}

// ---------------------------------------------------------------------------------------------
struct H5Reader::Impl {
  std::filesystem::path path;
  Handle file;
  std::uint64_t file_size = 0;
  std::unique_ptr<h5_internal::RawFile> raw;  // for variable-length strings, made on demand

  [[noreturn]] void Fail(const std::string& object, const std::string& what) const {
    throw Error(fmt::format("{}: {}: {}", path.string(), object, WithReason(what)));
  }

  const h5_internal::RawFile& Raw() {
    if (raw == nullptr) {
      hsize_t base = 0;
      Handle fcpl(H5Fget_create_plist(file.get()), H5Pclose);
      size_t addr_bytes = 0, length_bytes = 0;
      if (!fcpl.valid() || H5Pget_userblock(fcpl.get(), &base) < 0 ||
          H5Pget_sizes(fcpl.get(), &addr_bytes, &length_bytes) < 0 || addr_bytes != 8 ||
          length_bytes != 8) {
        throw Error(
            fmt::format("{}: variable-length strings in a file with {}-byte addresses "
                        "are not supported",
                        path.string(), addr_bytes));
      }
      raw = std::make_unique<h5_internal::RawFile>(path, base);
    }
    return *raw;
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
    if (H5Oget_info_by_name2(file.get(), dataset.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) {
      Fail(dataset, "cannot open (file damaged?)");
    }
    if (info.type != H5O_TYPE_DATASET) Fail(dataset, "is not a dataset");
    Handle ds(H5Dopen2(file.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.valid()) Fail(dataset, "cannot open (file damaged?)");
    return ds;
  }

  Handle OpenAttribute(const std::string& object, const std::string& name, H5T_class_t cls,
                       const char* kind, bool scalar = true) const {
    Handle obj = OpenObject(object);
    const htri_t exists = H5Aexists(obj.get(), name.c_str());
    if (exists < 0) Fail(object, fmt::format("cannot read attribute '{}'", name));
    if (exists == 0) Fail(object, fmt::format("attribute '{}' missing", name));
    Handle attr(H5Aopen(obj.get(), name.c_str(), H5P_DEFAULT), H5Aclose);
    if (!attr.valid()) Fail(object, fmt::format("cannot open attribute '{}'", name));
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    if (!type.valid() || !space.valid()) {
      Fail(object, fmt::format("cannot read attribute '{}'", name));
    }
    const H5T_class_t c = H5Tget_class(type.get());
    const bool numeric_ok = cls == H5T_FLOAT && c == H5T_INTEGER;  // 1 for 1.0
    const hssize_t points = H5Sget_simple_extent_npoints(space.get());
    const int rank = H5Sget_simple_extent_ndims(space.get());
    const size_t element = H5Tget_size(type.get());
    const bool size_ok = c == H5T_STRING || (element > 0 && element <= 16);
    if ((c != cls && !numeric_ok) || points < 0 || rank < 0 || rank > 1 ||
        (scalar && points != 1) || !size_ok) {
      Fail(object, fmt::format("attribute '{}' is not a {}", name, kind));
    }
    return attr;
  }

  // Dataset dimensions, checking the element class is numeric and the rank ≤ 2.
  std::vector<hsize_t> NumericShape(hid_t ds, const std::string& dataset) const {
    Handle type(H5Dget_type(ds), H5Tclose);
    const H5T_class_t c = H5Tget_class(type.get());
    if (c != H5T_FLOAT && c != H5T_INTEGER) Fail(dataset, "is not a floating-point dataset");
    // HDF5 sizes its conversion buffer by the file's element size: a damaged one asks for GBs.
    const size_t element = H5Tget_size(type.get());
    if (element == 0 || element > 16) {
      Fail(dataset, fmt::format("has {}-byte numbers (file damaged?)", element));
    }
    Handle space(H5Dget_space(ds), H5Sclose);
    int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0) Fail(dataset, "cannot read its shape (file damaged?)");
    if (rank > 2) Fail(dataset, fmt::format("has rank {}, expected 1 or 2", rank));
    std::vector<hsize_t> dims(static_cast<size_t>(rank));
    if (H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0) {
      Fail(dataset, "cannot read its shape (file damaged?)");
    }
    return dims;
  }

  // Refuses a read of `bytes` that the file cannot hold: unfiltered data is stored in the file
  // byte for byte; filtered (compressed) data is allowed 64 times the file size.
  void CheckReadSize(hid_t ds, const std::string& dataset, long double bytes) const {
    Handle dcpl(H5Dget_create_plist(ds), H5Pclose);
    const int filters = dcpl.valid() ? H5Pget_nfilters(dcpl.get()) : -1;
    if (filters < 0) Fail(dataset, "cannot read its storage properties (file damaged?)");
    const long double room = std::max<long double>(static_cast<long double>(file_size), 1 << 20);
    const long double limit = filters == 0 ? room : std::min<long double>(64 * room, 1ULL << 32);
    if (bytes > limit) {
      Fail(dataset, fmt::format("claims {:.0f} bytes of data, more than the file of {} bytes "
                                "can hold (file damaged?)",
                                static_cast<double>(bytes), file_size));
    }
  }

  // Reads a whole numeric dataset as doubles into `out` (row-major, `points` values).
  void ReadDoubles(hid_t ds, const std::string& dataset, hsize_t points, double* out) const {
    if (points == 0) return;
    if (H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) {
      Fail(dataset, "cannot read (file damaged?)");
    }
  }

  // Variable-length string elements decoded from the file bytes (see h5_vlen.h); `descriptors`
  // holds `count` 16-byte elements.
  std::vector<std::string> DecodeVlen(const std::string& object, const std::uint8_t* descriptors,
                                      std::uint64_t count) {
    std::vector<std::string> out;
    std::string why;
    if (!Raw().DecodeStrings(descriptors, count, &out, &why)) {
      Fail(object, fmt::format("damaged string ({})", why));
    }
    return out;
  }

  // Fixed-length strings of `width` bytes each: NUL-padded, NUL-terminated or space-padded,
  // up to the width (a value that fills it keeps its last character).
  static std::vector<std::string> SplitFixed(const std::vector<char>& buf, size_t width,
                                             hsize_t count, H5T_str_t pad) {
    std::vector<std::string> out;
    out.reserve(count);
    for (hsize_t i = 0; i < count; ++i) {
      const char* s = buf.data() + i * width;
      std::string v(s, strnlen(s, width));
      if (pad == H5T_STR_SPACEPAD) {
        while (!v.empty() && v.back() == ' ') v.pop_back();
      }
      out.push_back(std::move(v));
    }
    return out;
  }

  // Reads a string attribute (any rank ≤ 1).
  std::vector<std::string> ReadStringAttribute(const std::string& object, const std::string& name,
                                               bool scalar) {
    Handle attr = OpenAttribute(object, name, H5T_STRING, "string", scalar);
    Handle type(H5Aget_type(attr.get()), H5Tclose);
    Handle space(H5Aget_space(attr.get()), H5Sclose);
    const auto count = static_cast<hsize_t>(H5Sget_simple_extent_npoints(space.get()));
    const htri_t variable = H5Tis_variable_str(type.get());
    if (variable < 0) Fail(object, fmt::format("cannot read attribute '{}'", name));
    if (variable > 0) {
      // Located in the object header and decoded by hand: HDF5's own read overruns on a
      // damaged heap (the crash of issue 19).
      H5O_info_t info;
      Handle obj = OpenObject(object);
      if (H5Oget_info2(obj.get(), &info, H5O_INFO_BASIC) < 0) {
        Fail(object, fmt::format("cannot read attribute '{}'", name));
      }
      std::vector<std::uint8_t> data;
      std::string why;
      switch (Raw().VlenAttributeData(info.addr, name, count, &data, &why)) {
        case h5_internal::RawFile::Found::kData:
          return DecodeVlen(object + " attribute '" + name + "'", data.data(), count);
        case h5_internal::RawFile::Found::kDamaged:
          Fail(object, fmt::format("attribute '{}': damaged ({})", name, why));
        case h5_internal::RawFile::Found::kUnsupported:
          break;
      }
      // Shared or dense attribute storage (never written by dynid): HDF5's read.
      std::vector<char*> ptrs(count, nullptr);
      Handle mem = VariableStringType();
      if (H5Aread(attr.get(), mem.get(), ptrs.data()) < 0) {
        Fail(object, fmt::format("cannot read attribute '{}'", name));
      }
      std::vector<std::string> out;
      out.reserve(ptrs.size());
      for (char* p : ptrs) out.emplace_back(p != nullptr ? p : "");
      H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, ptrs.data());
      return out;
    }
    const size_t width = H5Tget_size(type.get());
    if (width == 0 || static_cast<long double>(width) * count > kMaxStringBytes ||
        static_cast<long double>(width) * count > static_cast<long double>(file_size)) {
      Fail(object, fmt::format("attribute '{}' claims more bytes than the file holds "
                               "(file damaged?)",
                               name));
    }
    std::vector<char> buf(width * count, '\0');
    // The file's type (same width and character set) with NULLPAD: HDF5 then copies all
    // `width` bytes (NULLTERM would overwrite the last one with the terminator).
    Handle mem(H5Tcopy(type.get()), H5Tclose);
    if (!mem.valid() || H5Tset_strpad(mem.get(), H5T_STR_NULLPAD) < 0 ||
        (count > 0 && H5Aread(attr.get(), mem.get(), buf.data()) < 0)) {
      Fail(object, fmt::format("cannot read attribute '{}'", name));
    }
    return SplitFixed(buf, width, count, H5Tget_strpad(type.get()));
  }
};

namespace {

// Reads everything dynid might read of an open file, bounded as H5Reader bounds it: every
// object (H5Ovisit), every attribute but variable-length strings (decoded by hand), and the
// data of every non-contiguous numeric or fixed-string dataset.
struct Walk {
  std::uint64_t file_size = 0;
  bool Fits(long double bytes) const {
    return bytes <= std::max<long double>(static_cast<long double>(file_size), 1 << 20) * 64;
  }
};

// Reads `points` values of an attribute's or dataset's file type `type` through
// read(memory type, buffer): numbers as doubles, fixed-length strings as their bytes; other
// types, and sizes Walk::Fits refuses, are not read.
template <typename Read>
void ReadNumbersOrFixedStrings(const Walk& walk, hid_t type, hssize_t points, Read read) {
  const H5T_class_t c = H5Tget_class(type);
  const size_t element = H5Tget_size(type);
  if ((c == H5T_INTEGER || c == H5T_FLOAT) && element > 0 && element <= 16 &&
      walk.Fits(points * 8.0L)) {
    std::vector<double> v(static_cast<size_t>(points));
    read(H5T_NATIVE_DOUBLE, v.data());
  } else if (c == H5T_STRING && H5Tis_variable_str(type) == 0) {
    const size_t width = H5Tget_size(type);
    if (width > 0 && walk.Fits(static_cast<long double>(width) * points)) {
      std::vector<char> v(width * static_cast<size_t>(points));
      Handle mem(H5Tcopy(type), H5Tclose);
      H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
      read(mem.get(), v.data());
    }
  }
}

herr_t WalkAttribute(hid_t loc, const char* name, const H5A_info_t* /*info*/, void* data) {
  const Walk& walk = *static_cast<const Walk*>(data);
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  if (!attr.valid() || !type.valid() || points <= 0) return 0;
  ReadNumbersOrFixedStrings(walk, type.get(), points, [&](hid_t mem_type, void* buffer) {
    H5Aread(attr.get(), mem_type, buffer);
  });
  return 0;
}

herr_t WalkObject(hid_t root, const char* name, const H5O_info_t* info, void* data) {
  const Walk& walk = *static_cast<const Walk*>(data);
  Handle obj(H5Oopen(root, name, H5P_DEFAULT), H5Oclose);
  if (!obj.valid()) return 0;
  hsize_t n = 0;
  H5Aiterate2(obj.get(), H5_INDEX_NAME, H5_ITER_NATIVE, &n, WalkAttribute, data);
  if (info->type != H5O_TYPE_DATASET) return 0;
  Handle type(H5Dget_type(obj.get()), H5Tclose);
  Handle space(H5Dget_space(obj.get()), H5Sclose);
  Handle dcpl(H5Dget_create_plist(obj.get()), H5Pclose);
  if (!type.valid() || !space.valid() || !dcpl.valid()) return 0;
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  if (points <= 0 || H5Pget_layout(dcpl.get()) == H5D_CONTIGUOUS) return 0;
  H5Pget_nfilters(dcpl.get());
  ReadNumbersOrFixedStrings(walk, type.get(), points, [&](hid_t mem_type, void* buffer) {
    H5Dread(obj.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer);
  });
  return 0;
}

// Files in the older formats (superblock version 0 or 1: older dynid, h5py's and MATLAB's
// defaults) have no metadata checksums, and HDF5 1.10.8 reads damaged metadata out of bounds
// (found by the fuzz targets: attribute messages decoded past their object header, among
// others). Such a file is first read in a forked child; if HDF5 dies or hangs there, the file
// is refused and this process never touches it. HDF5 is deterministic, so the reads that
// follow here are the ones that just succeeded. Newest-format files (what dynid writes) skip
// this: their metadata checksums refuse damage before it is decoded.
// Whether the file starts with the HDF5 signature and a superblock of version 2 or newer (the
// formats with metadata checksums).
bool HasChecksummedSuperblock(const std::filesystem::path& path) {
  // Read only: a failed close loses nothing.
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"),
                                                          &std::fclose);
  unsigned char head[9] = {};
  const bool read = f != nullptr && std::fread(head, 1, 9, f.get()) == 9;
  return read && std::memcmp(head, "\x89HDF\r\n\x1a\n", 8) == 0 && head[8] >= 2;
}

// The sandbox child: reads every object of the file and exits 0, or dies of what HDF5 does.
[[noreturn]] void ReadInChild(const std::filesystem::path& path, std::uint64_t file_size) {
  // Quiet, and dying of what kills it: no handlers of the parent (libFuzzer, sanitizers). A
  // handler that cannot be reset leaves the parent's, which also ends the child.
  for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) (void)std::signal(sig, SIG_DFL);
  if (__sanitizer_set_death_callback != nullptr) __sanitizer_set_death_callback(nullptr);
  const int null = ::open("/dev/null", O_WRONLY);
  if (null >= 0) ::dup2(null, STDERR_FILENO);
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file >= 0) {
    Walk walk{file_size};
    H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_NATIVE, WalkObject, &walk, H5O_INFO_BASIC);
    H5Fclose(file);
  }
  ::_exit(0);
}

// Waits up to 30 s for the child: on its pidfd when there is one (no polling delay). False if
// it did not end in time.
bool WaitForChild(pid_t child, int* status) {
  const int pidfd = static_cast<int>(::syscall(SYS_pidfd_open, child, 0));
  if (pidfd >= 0) {
    pollfd p{pidfd, POLLIN, 0};
    int r;
    do {
      r = ::poll(&p, 1, 30000);
    } while (r < 0 && errno == EINTR);
    ::close(pidfd);
    return r > 0 && ::waitpid(child, status, 0) == child;
  }
  bool done = false;
  for (int waited_ms = 0; waited_ms < 30000 && !done; ++waited_ms) {
    done = ::waitpid(child, status, WNOHANG) == child;
    if (!done) ::usleep(1000);
  }
  return done;
}

void CheckUnchecksummedFile(const std::filesystem::path& path, std::uint64_t file_size) {
  if (HasChecksummedSuperblock(path)) return;
  // Buffered output is flushed so that the child does not write it again; a failed flush only
  // risks that.
  (void)std::fflush(nullptr);
  const pid_t child = ::fork();
  if (child < 0) return;  // no sandbox to be had: read as before
  if (child == 0) ReadInChild(path, file_size);
  int status = 0;
  if (!WaitForChild(child, &status)) {
    ::kill(child, SIGKILL);
    ::waitpid(child, &status, 0);
    throw Error(
        fmt::format("{}: damaged (HDF5 does not finish reading its unchecksummed "
                    "metadata)",
                    path.string()));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw Error(
        fmt::format("{}: damaged (HDF5 fails on its unchecksummed metadata)", path.string()));
  }
}

}  // namespace

H5Reader::H5Reader(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  SilenceHdf5();
  impl_->path = path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw Error(fmt::format("{}: no such file", path.string()));
  }
  impl_->file_size = std::filesystem::file_size(path, ec);
  if (H5Fis_hdf5(path.c_str()) <= 0) {
    throw Error(fmt::format("{}: not a readable HDF5 file (foreign or truncated)", path.string()));
  }
  CheckUnchecksummedFile(path, impl_->file_size);
  impl_->file = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!impl_->file.valid()) {
    const std::string reason = WithReason("not a readable HDF5 file (foreign or truncated)");
    throw Error(fmt::format("{}: {}", path.string(), reason));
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
  if (!obj.valid()) impl_->Fail(object, "cannot open (file damaged?)");
  const htri_t exists = H5Aexists(obj.get(), name.c_str());
  if (exists < 0) impl_->Fail(object, fmt::format("cannot read attribute '{}'", name));
  return exists > 0;
}

H5Reader::Kind H5Reader::KindOf(const std::string& object) const {
  if (!Exists(object)) return Kind::kMissing;
  H5O_info_t info;
  if (H5Oget_info_by_name2(impl_->file.get(), object.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) <
      0) {
    impl_->Fail(object, "cannot open (file damaged?)");
  }
  if (info.type == H5O_TYPE_GROUP) return Kind::kGroup;
  if (info.type == H5O_TYPE_DATASET) return Kind::kDataset;
  return Kind::kOther;
}

std::string H5Reader::StringAttribute(const std::string& object, const std::string& name) const {
  return impl_->ReadStringAttribute(object, name, true).front();
}

std::vector<std::string> H5Reader::StringsAttribute(const std::string& object,
                                                    const std::string& name) const {
  return impl_->ReadStringAttribute(object, name, false);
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

std::vector<std::int64_t> H5Reader::NumericShape(const std::string& dataset) const {
  Handle ds = impl_->OpenDataset(dataset);
  std::vector<std::int64_t> out;
  for (hsize_t d : impl_->NumericShape(ds.get(), dataset)) {
    if (d > static_cast<hsize_t>(std::numeric_limits<std::int64_t>::max())) {
      impl_->Fail(dataset, "has an impossible size (file damaged?)");
    }
    out.push_back(static_cast<std::int64_t>(d));
  }
  return out;
}

bool H5Reader::HasChecksum(const std::string& dataset) const {
  Handle ds = impl_->OpenDataset(dataset);
  Handle dcpl(H5Dget_create_plist(ds.get()), H5Pclose);
  if (!dcpl.valid()) impl_->Fail(dataset, "cannot read its storage properties (file damaged?)");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) == 0) return true;  // no bytes to protect
  unsigned flags = 0;
  size_t n = 0;
  unsigned config = 0;
  return H5Pget_filter_by_id2(dcpl.get(), H5Z_FILTER_FLETCHER32, &flags, &n, nullptr, 0, nullptr,
                              &config) >= 0;
}

Eigen::MatrixXd H5Reader::ReadMatrix(const std::string& dataset, Eigen::Index rows,
                                     Eigen::Index cols) const {
  Handle ds = impl_->OpenDataset(dataset);
  std::vector<hsize_t> dims = impl_->NumericShape(ds.get(), dataset);
  if (dims.size() != 2) impl_->Fail(dataset, fmt::format("has rank {}, expected 2", dims.size()));
  impl_->CheckReadSize(ds.get(), dataset,
                       static_cast<long double>(dims[0]) * static_cast<long double>(dims[1]) * 8);
  const auto r = static_cast<Eigen::Index>(dims[0]);
  const auto c = static_cast<Eigen::Index>(dims[1]);
  if ((rows >= 0 && r != rows) || (cols >= 0 && c != cols)) {
    impl_->Fail(dataset, fmt::format("has shape {}x{}, expected {}x{}", r, c,
                                     rows >= 0 ? std::to_string(rows) : "*",
                                     cols >= 0 ? std::to_string(cols) : "*"));
  }
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rm(r, c);
  impl_->ReadDoubles(ds.get(), dataset, static_cast<hsize_t>(r) * static_cast<hsize_t>(c),
                     rm.data());
  return rm;
}

Eigen::VectorXd H5Reader::ReadVector(const std::string& dataset, Eigen::Index size) const {
  Handle ds = impl_->OpenDataset(dataset);
  std::vector<hsize_t> dims = impl_->NumericShape(ds.get(), dataset);
  if (dims.size() == 2 && dims[1] != 1) {
    impl_->Fail(dataset, fmt::format("has shape {}x{}, expected a vector", dims[0], dims[1]));
  }
  impl_->CheckReadSize(ds.get(), dataset, static_cast<long double>(dims.empty() ? 1 : dims[0]) * 8);
  const auto n = static_cast<Eigen::Index>(dims.empty() ? 1 : dims[0]);
  if (size >= 0 && n != size) {
    impl_->Fail(dataset, fmt::format("has {} entries, expected {}", n, size));
  }
  Eigen::VectorXd v(n);
  impl_->ReadDoubles(ds.get(), dataset, static_cast<hsize_t>(n), v.data());
  return v;
}

std::vector<std::string> H5Reader::ReadStrings(const std::string& dataset) const {
  Handle ds = impl_->OpenDataset(dataset);
  Handle type(H5Dget_type(ds.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING) impl_->Fail(dataset, "is not a string dataset");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  if (H5Sget_simple_extent_ndims(space.get()) != 1) impl_->Fail(dataset, "expected rank 1");
  hsize_t n = 0;
  if (H5Sget_simple_extent_dims(space.get(), &n, nullptr) < 0) {
    impl_->Fail(dataset, "cannot read its shape (file damaged?)");
  }
  if (n == 0) return {};
  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) impl_->Fail(dataset, "cannot read (file damaged?)");
  if (variable > 0) {
    // Contiguous (as older dynid wrote them): the 16-byte elements are read from the file and
    // decoded by hand, never by HDF5's overrunning variable-length read.
    const haddr_t offset = H5Dget_offset(ds.get());
    if (offset == HADDR_UNDEF) {
      impl_->Fail(dataset, "variable-length strings not stored contiguously are not supported");
    }
    if (n > impl_->file_size / 16) impl_->Fail(dataset, "holds more strings than the file");
    std::vector<std::uint8_t> raw;
    if (!impl_->Raw().Read(offset, n * 16, &raw)) {
      impl_->Fail(dataset, "damaged (its strings lie beyond the end of the file)");
    }
    return impl_->DecodeVlen(dataset, raw.data(), n);
  }
  const size_t size = H5Tget_size(type.get());
  impl_->CheckReadSize(ds.get(), dataset, static_cast<long double>(size) * n);
  if (size == 0 || static_cast<long double>(size) * n > kMaxStringBytes) {
    impl_->Fail(dataset, "claims more bytes than the file holds (file damaged?)");
  }
  std::vector<char> buf(n * size, '\0');
  Handle mem(H5Tcopy(type.get()), H5Tclose);  // as for attributes: all `size` bytes
  if (!mem.valid() || H5Tset_strpad(mem.get(), H5T_STR_NULLPAD) < 0 ||
      H5Dread(ds.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0) {
    impl_->Fail(dataset, "cannot read (file damaged?)");
  }
  return Impl::SplitFixed(buf, size, n, H5Tget_strpad(type.get()));
}

std::vector<std::string> H5Reader::Children(const std::string& group) const {
  if (!LinkExists(impl_->file.get(), group)) impl_->Fail(group, "missing or not a group");
  Handle g(H5Gopen2(impl_->file.get(), group.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) impl_->Fail(group, "missing or not a group");
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t* info, void* data) -> herr_t {
    if (info != nullptr && info->type == H5L_TYPE_HARD) {
      static_cast<std::vector<std::string>*>(data)->emplace_back(name);
    }
    return 0;
  };
  if (H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names) < 0) {
    impl_->Fail(group, "cannot list its members (file damaged?)");
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace dynid::io
