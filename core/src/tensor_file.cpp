#include "umf/core/tensor_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <limits>

#define XXH_INLINE_ALL
#include <xxhash.h>

#include "umf/atomic_file.h"
#include "umf/core/error.h"
#include "umf/json_limits.h"

namespace umf {

namespace {
constexpr char kMagic[8] = {'U', 'M', 'F', 'T', 'N', 'S', 'R', '1'};
constexpr size_t kPrelude = 24;
constexpr size_t kAlign = 64;
// Sizes past this are refused outright (2^40 elements, 8 TiB of float64).
constexpr int64_t kMaxDim = int64_t{1} << 40;

uint64_t read_u64(const std::byte* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<uint64_t>(p[i]);
  return v;
}

void append_u64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

std::string hex64(uint64_t v) {
  static const char* digits = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i, v >>= 4) s[i] = digits[v & 0xf];
  return s;
}

size_t align_up(size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

// numel of a shape; false on a negative, huge or overflowing size.
bool checked_numel(const std::vector<int64_t>& shape, int64_t& numel) {
  numel = 1;
  for (int64_t d : shape) {
    if (d < 0 || d > kMaxDim) return false;
    if (d != 0 && numel > std::numeric_limits<int64_t>::max() / d) return false;
    numel *= d;
  }
  return numel <= kMaxDim;
}
}  // namespace

TensorDtype dtype_from_name(const std::string& name) {
  if (name == "float32") return TensorDtype::kFloat32;
  if (name == "float16") return TensorDtype::kFloat16;
  if (name == "bfloat16") return TensorDtype::kBFloat16;
  if (name == "int64") return TensorDtype::kInt64;
  throw InvalidArgument("unknown tensor dtype '" + name + "'");
}

const char* dtype_name(TensorDtype dtype) {
  switch (dtype) {
    case TensorDtype::kFloat32: return "float32";
    case TensorDtype::kFloat16: return "float16";
    case TensorDtype::kBFloat16: return "bfloat16";
    case TensorDtype::kInt64: return "int64";
  }
  return "?";
}

int dtype_size(TensorDtype dtype) {
  switch (dtype) {
    case TensorDtype::kFloat32: return 4;
    case TensorDtype::kFloat16: return 2;
    case TensorDtype::kBFloat16: return 2;
    case TensorDtype::kInt64: return 8;
  }
  return 0;
}

int64_t TensorRecord::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

void write_tensor_file(const std::string& path, const std::string& format, int64_t version,
                       const nlohmann::json& metadata, const std::vector<TensorToWrite>& tensors) {
  nlohmann::json index = nlohmann::json::object();
  size_t data_size = 0;
  for (const auto& t : tensors) {
    int64_t numel = 0;
    if (!checked_numel(t.shape, numel) || static_cast<size_t>(numel) * dtype_size(t.dtype) != t.bytes)
      throw InvalidArgument("tensor file: tensor '" + t.name + "' has " + std::to_string(t.bytes) +
                            " bytes, which does not match its shape");
    if (index.contains(t.name)) throw InvalidArgument("tensor file: two tensors named '" + t.name + "'");
    const size_t begin = align_up(data_size);
    index[t.name] = {{"dtype", dtype_name(t.dtype)},
                     {"shape", t.shape},
                     {"offsets", {begin, begin + t.bytes}},
                     {"xxh3", hex64(XXH3_64bits(t.data, t.bytes))}};
    data_size = begin + t.bytes;
  }
  nlohmann::json header = {{"format", format}, {"version", version}, {"metadata", metadata}, {"tensors", index}};
  const std::string text = header.dump();
  std::string out(kMagic, sizeof kMagic);
  append_u64(out, text.size());
  append_u64(out, XXH3_64bits(text.data(), text.size()));
  out += text;
  out.resize(align_up(out.size()), '\0');
  const size_t data_start = out.size();
  out.resize(data_start + data_size, '\0');
  for (const auto& t : tensors) {
    const auto& offsets = index[t.name]["offsets"];
    if (t.bytes) std::memcpy(&out[data_start + offsets[0].get<size_t>()], t.data, t.bytes);
  }
  write_file_atomic(path, out);
}

bool TensorFile::has_magic(const std::string& path) {
  char head[sizeof kMagic] = {};
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const ssize_t n = ::read(fd, head, sizeof head);
  ::close(fd);
  return n == static_cast<ssize_t>(sizeof head) && std::memcmp(head, kMagic, sizeof kMagic) == 0;
}

namespace {

std::shared_ptr<void> map_file(const std::string& path, size_t& size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw DataError(path, std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw DataError(path, "not a regular file");
  }
  size = static_cast<size_t>(st.st_size);
  if (size < kPrelude) {
    ::close(fd);
    throw DataError(path, "file of " + std::to_string(size) + " bytes is too short for a tensor file");
  }
  void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) throw DataError(path, std::string("cannot map: ") + std::strerror(errno));
  return std::shared_ptr<void>(p, [size](void* q) { ::munmap(q, size); });
}

TensorRecord parse_record(const std::string& path, const std::string& name, const nlohmann::json& j,
                          const std::byte* data, size_t data_size, const TensorFileLimits& limits,
                          std::pair<uint64_t, uint64_t>& range) {
  auto bad = [&](const std::string& what) { return DataError(path, "tensor '" + name + "': " + what); };
  if (!j.is_object()) throw bad("its entry is not an object");
  TensorRecord r;
  try {
    r.dtype = dtype_from_name(j.at("dtype").get<std::string>());
  } catch (const std::exception&) {
    throw bad("missing or unknown dtype");
  }
  const auto& shape = j.contains("shape") ? j["shape"] : nlohmann::json();
  if (!shape.is_array() || shape.size() > static_cast<size_t>(limits.max_rank)) throw bad("shape is not a short list");
  for (const auto& d : shape) {
    if (!d.is_number_integer()) throw bad("shape holds a non-integer");
    r.shape.push_back(d.get<int64_t>());
  }
  int64_t numel = 0;
  if (!checked_numel(r.shape, numel)) throw bad("shape is negative or too large");
  const auto& offsets = j.contains("offsets") ? j["offsets"] : nlohmann::json();
  if (!offsets.is_array() || offsets.size() != 2 || !offsets[0].is_number_unsigned() ||
      !offsets[1].is_number_unsigned())
    throw bad("offsets must be two non-negative integers");
  const uint64_t begin = offsets[0].get<uint64_t>(), end = offsets[1].get<uint64_t>();
  if (begin > end || end > data_size)
    throw bad("byte range [" + std::to_string(begin) + ", " + std::to_string(end) + ") runs past the data section of " +
              std::to_string(data_size) + " bytes (truncated or damaged)");
  if (begin % kAlign != 0) throw bad("byte range is not 64-byte aligned");
  r.bytes = static_cast<size_t>(end - begin);
  if (r.bytes != static_cast<size_t>(numel) * dtype_size(r.dtype))
    throw bad(std::to_string(r.bytes) + " bytes do not hold its shape");
  r.data = data + begin;
  const auto& sum = j.contains("xxh3") ? j["xxh3"] : nlohmann::json();
  if (!sum.is_string() || sum.get<std::string>() != hex64(XXH3_64bits(r.data, r.bytes)))
    throw bad("checksum mismatch (the file is damaged)");
  range = {begin, end};
  return r;
}

}  // namespace

TensorFile TensorFile::open(const std::string& path, const std::string& expected_format,
                            const TensorFileLimits& limits) {
  size_t size = 0;
  auto mapped = map_file(path, size);
  const auto* bytes = static_cast<const std::byte*>(mapped.get());
  if (std::memcmp(bytes, kMagic, sizeof kMagic) != 0) throw DataError(path, "not a UMF tensor file (no UMFTNSR1 magic)");
  const uint64_t header_size = read_u64(bytes + 8);
  if (header_size > limits.max_header_bytes || header_size > size - kPrelude)
    throw DataError(path, "header of " + std::to_string(header_size) + " bytes runs past the file's " +
                              std::to_string(size) + " bytes (truncated or damaged)");
  const char* header = reinterpret_cast<const char*>(bytes + kPrelude);
  if (XXH3_64bits(header, header_size) != read_u64(bytes + 16))
    throw DataError(path, "header checksum mismatch (the file is damaged)");
  const std::string_view text(header, header_size);
  check_json_nesting(text, path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw DataError(path, std::string("header is not valid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("format") || j["format"] != expected_format)
    throw DataError(path, "not a " + expected_format + " file");
  if (!j.contains("version") || !j["version"].is_number_integer()) throw DataError(path, "header has no version");
  if (!j.contains("tensors") || !j["tensors"].is_object()) throw DataError(path, "header has no tensor index");
  if (j["tensors"].size() > limits.max_tensors) throw DataError(path, "header lists too many tensors");
  const size_t data_start = align_up(kPrelude + header_size);
  if (data_start > size) throw DataError(path, "file ends before its data section (truncated)");

  TensorFile file;
  file.path_ = path;
  file.version_ = j["version"].get<int64_t>();
  file.metadata_ = j.contains("metadata") ? j["metadata"] : nlohmann::json::object();
  std::vector<std::pair<uint64_t, uint64_t>> ranges;
  for (const auto& [name, entry] : j["tensors"].items()) {
    std::pair<uint64_t, uint64_t> range;
    file.tensors_[name] = parse_record(path, name, entry, bytes + data_start, size - data_start, limits, range);
    if (range.first != range.second) ranges.push_back(range);
  }
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second) throw DataError(path, "two tensors share bytes");
  file.mapping_ = std::move(mapped);
  return file;
}

const TensorRecord& TensorFile::at(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) throw DataError(path_, "tensor '" + name + "' is missing");
  return it->second;
}

}  // namespace umf
