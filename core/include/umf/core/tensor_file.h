// The project's weight files: data only, never code. The layout follows
// safetensors (a JSON header naming each tensor's dtype, shape and byte range,
// then the raw bytes), with a magic, a checksum of the header and one per
// tensor, so that a damaged file is refused by name:
//
//   bytes  0..7    magic "UMFTNSR1"
//   bytes  8..15   H, the header's length (uint64, little-endian)
//   bytes 16..23   XXH3-64 of the header's bytes (uint64, little-endian)
//   bytes 24..24+H the header, UTF-8 JSON:
//                  {"format": NAME, "version": V, "metadata": {...},
//                   "tensors": {NAME: {"dtype": "float32"|"float16"|"bfloat16"|"int64",
//                                      "shape": [..], "offsets": [BEGIN, END],
//                                      "xxh3": "16 hex digits"}, ...}}
//   then zero padding to a multiple of 64, then the data section to the end of
//   the file; BEGIN and END count from the data section's first byte.
//
// Reading parses nothing but JSON and checks every length, shape and byte
// range against the file before any of it is used. Torch-free.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace umf {

enum class TensorDtype { kFloat32, kFloat16, kBFloat16, kInt64 };

// "float32", ...; throws InvalidArgument for an unknown name.
TensorDtype dtype_from_name(const std::string& name);
const char* dtype_name(TensorDtype dtype);
int dtype_size(TensorDtype dtype);

// One tensor to write: its bytes are those of a C-contiguous array.
struct TensorToWrite {
  std::string name;
  TensorDtype dtype = TensorDtype::kFloat32;
  std::vector<int64_t> shape;
  const void* data = nullptr;
  size_t bytes = 0;
};

// One tensor read: `data` points into the file's mapping and stays valid as
// long as the TensorFile lives.
struct TensorRecord {
  TensorDtype dtype = TensorDtype::kFloat32;
  std::vector<int64_t> shape;
  const std::byte* data = nullptr;
  size_t bytes = 0;
  int64_t numel() const;
};

// Limits a reader enforces before anything is allocated.
struct TensorFileLimits {
  uint64_t max_header_bytes = 64ull << 20;
  int max_rank = 8;
  size_t max_tensors = 100000;
};

// Writes atomically (temporary file beside the target, then rename). Throws
// InvalidArgument for a tensor whose byte count does not match its shape or
// for two tensors of one name, DataError when the file cannot be written.
void write_tensor_file(const std::string& path, const std::string& format, int64_t version,
                       const nlohmann::json& metadata, const std::vector<TensorToWrite>& tensors);

// A tensor file opened read-only (memory-mapped). Every structural check and
// every checksum is done by open(); it throws DataError naming the file and
// the problem (not this format, a header longer than the file, a tensor
// whose range runs past the end or overlaps another, a checksum mismatch...).
class TensorFile {
 public:
  static TensorFile open(const std::string& path, const std::string& expected_format,
                         const TensorFileLimits& limits = {});
  // True when the file starts with this format's magic.
  static bool has_magic(const std::string& path);

  const std::string& path() const { return path_; }
  int64_t version() const { return version_; }
  const nlohmann::json& metadata() const { return metadata_; }
  const std::map<std::string, TensorRecord>& tensors() const { return tensors_; }
  // Throws DataError naming the file when the tensor is absent.
  const TensorRecord& at(const std::string& name) const;

 private:
  std::string path_;
  int64_t version_ = 0;
  nlohmann::json metadata_;
  std::map<std::string, TensorRecord> tensors_;
  std::shared_ptr<const void> mapping_;  // the file, mapped read-only
};

}  // namespace umf
