// Every file the project writes goes through here: written to a temporary
// file beside the target, then renamed, so a failure leaves nothing half-written.
#pragma once

#include <string>

namespace umf {

// Throws DataError naming the path when the folder is missing or not writable.
void write_file_atomic(const std::string& path, const std::string& bytes);

}  // namespace umf
