// Captions in the HumanML3D style: a subject, one verb phrase per action in
// order, joined by sequence words ("then", "and then", "after that").
#include <algorithm>

#include "choreography_detail.h"

namespace umf::choreo {
namespace {

const std::vector<std::string>& subjects() {
  static const std::vector<std::string> s = {"a person", "someone",   "the person", "a man",  "a woman", "a figure",
                                               "somebody", "the man",   "the woman",  "a boy",  "a girl",  "a character"};
  return s;
}

std::string join_sequence(const std::vector<std::string>& parts, Rng& rng) {
  if (parts.size() == 1) return parts[0];
  if (parts.size() == 2) {
    static const std::vector<std::string> glue = {", then ", " and then ", ", and after that ", " and then ", ", then "};
    return parts[0] + rng.pick(glue) + parts[1];
  }
  static const std::vector<std::string> mid = {", then ", ", ", " and then "};
  static const std::vector<std::string> last = {", and finally ", ", and then ", ", then "};
  std::string out = parts[0];
  for (size_t i = 1; i + 1 < parts.size(); ++i) out += rng.pick(mid) + parts[i];
  return out + rng.pick(last) + parts.back();
}

}  // namespace

std::vector<std::string> sequence_captions(const std::vector<Action>& actions, Rng& rng, int count) {
  std::vector<std::string> out;
  for (int attempt = 0; attempt < 8 * count && static_cast<int>(out.size()) < count; ++attempt) {
    std::vector<std::string> parts;
    for (const auto& a : actions)
      if (!a.phrases.empty()) parts.push_back(rng.pick(a.phrases));
    std::string text = rng.pick(subjects()) + " " + join_sequence(parts, rng) + ".";
    if (std::find(out.begin(), out.end(), text) == out.end()) out.push_back(text);
  }
  return out;
}

std::vector<std::string> scene_captions(const std::vector<std::string>& phrasings, Rng& rng, int count) {
  std::vector<std::string> pool = phrasings;
  std::vector<std::string> out;
  while (static_cast<int>(out.size()) < count && !pool.empty()) {
    size_t i = static_cast<size_t>(rng.integer(0, static_cast<int>(pool.size()) - 1));
    out.push_back(pool[i]);
    pool.erase(pool.begin() + static_cast<long>(i));
  }
  return out;
}

}  // namespace umf::choreo
