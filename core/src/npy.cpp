#include "umf/core/npy.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>


#include "umf/core/error.h"

namespace umf {
namespace {

// Value of a key in the header dict, e.g. 'descr': '<f4'.
std::string header_value(const std::string& header, const std::string& key, const std::string& path) {
  auto pos = header.find("'" + key + "'");
  if (pos == std::string::npos) throw DataError(path, "npy header has no '" + key + "' entry");
  pos = header.find(':', pos);
  if (pos == std::string::npos) throw DataError(path, "npy header is malformed");
  ++pos;
  while (pos < header.size() && header[pos] == ' ') ++pos;
  if (pos >= header.size()) throw DataError(path, "npy header is malformed");
  if (header[pos] == '\'') {
    auto end = header.find('\'', pos + 1);
    if (end == std::string::npos) throw DataError(path, "npy header is malformed");
    return header.substr(pos + 1, end - pos - 1);
  }
  if (header[pos] == '(') {
    auto end = header.find(')', pos);
    if (end == std::string::npos) throw DataError(path, "npy header is malformed");
    return header.substr(pos + 1, end - pos - 1);
  }
  auto end = header.find_first_of(",}", pos);
  return header.substr(pos, end - pos);
}

template <typename T>
T byteswapped(T v) {
  unsigned char* b = reinterpret_cast<unsigned char*>(&v);
  for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  return v;
}

template <typename T>
void convert(const char* src, size_t count, bool swap, std::vector<float>& out) {
  out.resize(count);
  for (size_t i = 0; i < count; ++i) {
    T v;
    std::memcpy(&v, src + i * sizeof(T), sizeof(T));
    if (swap) v = byteswapped(v);
    out[i] = static_cast<float>(v);
  }
}

}  // namespace

int64_t FloatArray::row_size() const {
  if (shape.empty()) return 1;
  return std::accumulate(shape.begin() + 1, shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

FloatArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DataError(path, "cannot open file");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) throw DataError(path, "not an npy file (bad magic)");
  int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, header_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw DataError(path, "npy header is truncated");
    for (int i = 0; i < 4; ++i) header_len |= static_cast<size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    header_start = 12;
  } else {
    throw DataError(path, "unsupported npy format version " + std::to_string(major));
  }
  if (header_start + header_len > bytes.size()) throw DataError(path, "npy header is truncated");
  std::string header = bytes.substr(header_start, header_len);

  std::string descr = header_value(header, "descr", path);
  std::string fortran = header_value(header, "fortran_order", path);
  if (fortran.find("True") != std::string::npos) throw DataError(path, "Fortran-order arrays are not supported");

  FloatArray out;
  std::stringstream shape_text(header_value(header, "shape", path));
  std::string item;
  while (std::getline(shape_text, item, ',')) {
    auto first = item.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    try {
      out.shape.push_back(std::stoll(item.substr(first)));
    } catch (...) {
      throw DataError(path, "npy shape is malformed");
    }
  }
  if (out.shape.size() > 8) throw DataError(path, "npy shape has more than 8 dimensions");
  // The element count is checked against the file's own size as it grows,
  // so a shape claiming more than the file holds can never wrap around.
  const size_t most = bytes.size();
  size_t count = 1;
  for (auto d : out.shape) {
    if (d < 0) throw DataError(path, "npy shape is negative");
    if (d != 0 && count > most / static_cast<size_t>(d))
      throw DataError(path, "npy shape claims more elements than the file's " + std::to_string(most) + " bytes hold");
    count *= static_cast<size_t>(d);
  }

  if (descr.size() < 3) throw DataError(path, "unsupported npy dtype '" + descr + "'");
  char order = descr[0];
  std::string kind = descr.substr(1);
  bool host_little = true;
  {
    uint16_t probe = 1;
    host_little = *reinterpret_cast<unsigned char*>(&probe) == 1;
  }
  bool swap = (order == '>' && host_little) || (order == '<' && !host_little);
  size_t item_size = 0;
  if (kind == "f4" || kind == "i4") item_size = 4;
  else if (kind == "f8" || kind == "i8") item_size = 8;
  else if (kind == "u1") item_size = 1;
  else throw DataError(path, "unsupported npy dtype '" + descr + "' (expected float32/float64/int32/int64/uint8)");

  size_t data_start = header_start + header_len;
  size_t have = bytes.size() - data_start;
  if (have < count * item_size)
    throw DataError(path, "npy data is truncated: expected " + std::to_string(count * item_size) + " bytes, found " +
                              std::to_string(have));
  const char* src = bytes.data() + data_start;
  if (kind == "f4") convert<float>(src, count, swap, out.data);
  else if (kind == "f8") convert<double>(src, count, swap, out.data);
  else if (kind == "i4") convert<int32_t>(src, count, swap, out.data);
  else if (kind == "i8") convert<int64_t>(src, count, swap, out.data);
  else convert<uint8_t>(src, count, false, out.data);
  return out;
}

void write_npy(const std::string& path, const FloatArray& array) {
  size_t count = 1;
  for (auto d : array.shape) count *= static_cast<size_t>(d);
  if (count != array.data.size()) throw Error(path + ": array shape does not match its data");
  std::string shape;
  for (size_t i = 0; i < array.shape.size(); ++i) shape += std::to_string(array.shape[i]) + ", ";
  if (array.shape.size() > 1) shape.resize(shape.size() - 2);
  else if (array.shape.size() == 1) shape.resize(shape.size() - 1);
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + shape + "), }";
  size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::string bytes = "\x93NUMPY";
  bytes += '\x01';
  bytes += '\x00';
  bytes += static_cast<char>(header.size() & 0xff);
  bytes += static_cast<char>((header.size() >> 8) & 0xff);
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(array.data.data()), count * sizeof(float));
  write_file_atomic(path, bytes);
}

}  // namespace umf
