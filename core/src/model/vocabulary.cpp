#include "umf/model/vocabulary.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

#include "umf/core/error.h"

namespace umf {

namespace {
const char* const kSpecials[] = {"<pad>", "<unk>", "<bos>", "<eos>"};
const char* const kPunctuation[] = {".", ",", "!", "?", ";", ":", "-", "(", ")", "\""};

bool word_char(unsigned char c) { return std::isalnum(c) || c == '\'' || c >= 0x80; }
}  // namespace

Vocabulary::Vocabulary() {
  for (const char* s : kSpecials) add_word(s);
  for (const char* p : kPunctuation) add_word(p);
}

std::vector<std::string> Vocabulary::split(const std::string& text) {
  std::vector<std::string> out;
  std::string word;
  for (unsigned char c : text) {
    if (word_char(c)) {
      word.push_back(static_cast<char>(std::tolower(c)));
      continue;
    }
    if (!word.empty()) out.push_back(word), word.clear();
    if (!std::isspace(c)) out.emplace_back(1, static_cast<char>(c));
  }
  if (!word.empty()) out.push_back(word);
  return out;
}

Vocabulary Vocabulary::build(const std::vector<std::string>& texts, int min_count, int max_size) {
  std::map<std::string, int> counts;
  for (const auto& t : texts)
    for (const auto& w : split(t)) ++counts[w];
  std::vector<std::pair<std::string, int>> sorted(counts.begin(), counts.end());
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  Vocabulary v;
  for (const auto& [w, n] : sorted) {
    if (n < min_count) break;
    if (max_size >= 0 && v.size() >= max_size) break;
    v.add_word(w);
  }
  return v;
}

int64_t Vocabulary::add_word(const std::string& word) {
  auto it = index_.find(word);
  if (it != index_.end()) return it->second;
  int64_t id = size();
  words_.push_back(word);
  index_[word] = id;
  return id;
}

void Vocabulary::add_alias(const std::string& word, const std::string& known) {
  auto it = index_.find(known);
  if (it == index_.end()) throw InvalidArgument("vocabulary: cannot alias '" + word + "' to unknown word '" + known + "'");
  if (index_.count(word)) return;
  index_[word] = it->second;
  aliases_.emplace_back(word, known);
}

int64_t Vocabulary::id(const std::string& word) const {
  auto it = index_.find(word);
  return it == index_.end() ? kUnk : it->second;
}

Vocabulary::Encoded Vocabulary::encode(const std::string& text, int max_len) const {
  if (max_len < 2) throw InvalidArgument("vocabulary: max_len must hold BOS and EOS");
  Encoded e;
  e.ids.push_back(kBos);
  std::set<std::string> seen;
  for (const auto& w : split(text)) {
    int64_t i = id(w);
    if (i == kUnk && seen.insert(w).second) e.unknown_words.push_back(w);
    if (static_cast<int>(e.ids.size()) < max_len - 1) e.ids.push_back(i);
  }
  e.ids.push_back(kEos);
  return e;
}

nlohmann::json Vocabulary::to_json() const {
  nlohmann::json aliases = nlohmann::json::array();
  for (const auto& [w, k] : aliases_) aliases.push_back({w, k});
  return {{"words", words_}, {"aliases", aliases}};
}

Vocabulary Vocabulary::from_json(const nlohmann::json& j) {
  auto words = j.at("words").get<std::vector<std::string>>();
  if (words.size() < 4 || words[0] != kSpecials[0] || words[1] != kSpecials[1] || words[2] != kSpecials[2] ||
      words[3] != kSpecials[3])
    throw InvalidArgument("vocabulary: the first four words must be the special tokens");
  Vocabulary v;
  v.words_.clear();
  v.index_.clear();
  for (const auto& w : words) {
    if (v.contains(w)) throw InvalidArgument("vocabulary: duplicate word '" + w + "'");
    v.add_word(w);
  }
  for (const auto& a : j.at("aliases")) v.add_alias(a.at(0).get<std::string>(), a.at(1).get<std::string>());
  return v;
}

}  // namespace umf
