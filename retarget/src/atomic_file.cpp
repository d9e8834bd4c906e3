#include "umf/atomic_file.h"

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "umf/error.h"

namespace umf {

void write_file_atomic(const std::string& path, const std::string& bytes) {
  namespace fs = std::filesystem;
  fs::path target(path);
  fs::path tmp = target;
  tmp += ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw DataError(path, "cannot write file (folder missing or not writable)");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw DataError(path, "write failed (disk full?)");
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    const std::string reason = fs::is_directory(target) ? "it is a folder" : ec.message();
    fs::remove(tmp, ec);
    throw DataError(path, "cannot move the finished file into place: " + reason);
  }
}

}  // namespace umf
