// Limits every JSON reader of the project applies before parsing, so that a
// hostile file cannot exhaust the stack or memory.
#pragma once

#include <string>
#include <string_view>

namespace umf {

// Deepest nesting of arrays and objects a project file may have.
constexpr int kMaxJsonDepth = 64;

// Throws DataError naming `source` when `text` nests arrays or objects deeper
// than max_depth (brackets inside strings are not counted).
void check_json_nesting(std::string_view text, const std::string& source, int max_depth = kMaxJsonDepth);

}  // namespace umf
