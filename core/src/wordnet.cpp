#include "umf/core/wordnet.h"

#include <algorithm>
#include <cctype>
#include <deque>
#include <fstream>
#include <sstream>

#include "umf/core/error.h"

namespace umf {
namespace {

const char* kPosNames[] = {"verb", "noun", "adj", "adv"};
const char kPosLetters[] = {'v', 'n', 'a', 'r'};

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// WordNet's morphological detachment rules (suffix, replacement), all parts of speech.
const std::vector<std::pair<std::string, std::string>>& detachment_rules() {
  static const std::vector<std::pair<std::string, std::string>> rules = {
      {"s", ""},     {"ses", "s"},  {"xes", "x"},  {"zes", "z"},   {"ches", "ch"}, {"shes", "sh"},
      {"men", "man"}, {"ies", "y"}, {"es", "e"},   {"es", ""},     {"ed", "e"},    {"ed", ""},
      {"ing", "e"},  {"ing", ""},   {"er", ""},    {"est", ""},    {"er", "e"},    {"est", "e"}};
  return rules;
}

}  // namespace

std::vector<std::string> candidate_base_forms(const std::string& word) {
  std::string w = lower(word);
  std::vector<std::string> out = {w};
  for (const auto& [suffix, rep] : detachment_rules()) {
    if (w.size() > suffix.size() + 1 && w.compare(w.size() - suffix.size(), suffix.size(), suffix) == 0) {
      std::string base = w.substr(0, w.size() - suffix.size()) + rep;
      if (std::find(out.begin(), out.end(), base) == out.end()) out.push_back(base);
      // Doubled consonants: "stepping" -> "stepp" -> "step".
      if (rep.empty() && base.size() > 2 && base.back() == base[base.size() - 2]) {
        std::string undoubled = base.substr(0, base.size() - 1);
        if (std::find(out.begin(), out.end(), undoubled) == out.end()) out.push_back(undoubled);
      }
    }
  }
  return out;
}

WordNet WordNet::load(const std::string& dir) {
  WordNet wn;
  // Synsets are keyed by (pos, byte offset) in the data files.
  std::unordered_map<std::string, int> synset_of;
  std::vector<std::vector<std::string>> pending_hypernyms;
  for (int p = 0; p < 4; ++p) {
    std::string path = dir + "/data." + kPosNames[p];
    std::ifstream in(path);
    if (!in) throw DataError(path, "cannot open WordNet data file (install the wordnet-base package)");
    std::string line;
    size_t line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (line.empty() || line[0] == ' ') continue;  // licence header
      std::istringstream fields(line);
      std::string offset, lex_filenum, ss_type, w_cnt_hex;
      fields >> offset >> lex_filenum >> ss_type >> w_cnt_hex;
      if (!fields) throw DataError(path, "malformed synset at line " + std::to_string(line_no));
      int w_cnt = std::stoi(w_cnt_hex, nullptr, 16);
      Synset s;
      for (int i = 0; i < w_cnt; ++i) {
        std::string word, lex_id;
        fields >> word >> lex_id;
        auto paren = word.find('(');  // adjective markers like "big(a)"
        if (paren != std::string::npos) word = word.substr(0, paren);
        s.words.push_back(lower(word));
      }
      int p_cnt = 0;
      fields >> p_cnt;
      std::vector<std::string> hypernyms;
      for (int i = 0; i < p_cnt; ++i) {
        std::string symbol, target, pos, source_target;
        fields >> symbol >> target >> pos >> source_target;
        if (symbol == "@" || symbol == "@i" || symbol == "&") hypernyms.push_back(pos.substr(0, 1) + target);
      }
      if (!fields) throw DataError(path, "malformed synset at line " + std::to_string(line_no));
      char letter = kPosLetters[p];
      if (ss_type == "s") letter = 'a';
      synset_of[std::string(1, letter) + offset] = static_cast<int>(wn.synsets_.size());
      wn.synsets_.push_back(std::move(s));
      pending_hypernyms.push_back(std::move(hypernyms));
    }
  }
  for (size_t i = 0; i < wn.synsets_.size(); ++i)
    for (const auto& key : pending_hypernyms[i]) {
      std::string k = key;
      if (k[0] == 's') k[0] = 'a';
      auto it = synset_of.find(k);
      if (it != synset_of.end()) wn.synsets_[i].hypernyms.push_back(it->second);
    }

  for (int p = 0; p < 4; ++p) {
    std::string path = dir + "/index." + kPosNames[p];
    std::ifstream in(path);
    if (!in) throw DataError(path, "cannot open WordNet index file (install the wordnet-base package)");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == ' ') continue;
      std::istringstream fields(line);
      std::string lemma, pos;
      int synset_cnt = 0, p_cnt = 0;
      fields >> lemma >> pos >> synset_cnt >> p_cnt;
      for (int i = 0; i < p_cnt; ++i) {
        std::string symbol;
        fields >> symbol;
      }
      int sense_cnt = 0, tagsense_cnt = 0;
      fields >> sense_cnt >> tagsense_cnt;
      auto& senses = wn.index_[lemma];
      for (int i = 0; i < synset_cnt; ++i) {
        std::string offset;
        fields >> offset;
        auto it = synset_of.find(std::string(1, kPosLetters[p]) + offset);
        if (it == synset_of.end()) {
          // satellites of adjectives are stored under 'a'
          it = synset_of.find("a" + offset);
        }
        if (it != synset_of.end()) senses.push_back(it->second);
      }
    }
  }

  for (const char* pos : {"verb", "noun", "adj", "adv"}) {
    std::string path = dir + "/" + pos + ".exc";
    std::ifstream in(path);
    if (!in) throw DataError(path, "cannot open WordNet exception list");
    std::string inflected, base;
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      fields >> inflected;
      while (fields >> base) wn.exceptions_[inflected].push_back(base);
    }
  }
  return wn;
}

std::vector<std::string> WordNet::lemmas(const std::string& word) const {
  std::string w = lower(word);
  std::vector<std::string> out;
  auto add = [&](const std::string& l) {
    if (index_.count(l) && std::find(out.begin(), out.end(), l) == out.end()) out.push_back(l);
  };
  add(w);
  auto ex = exceptions_.find(w);
  if (ex != exceptions_.end())
    for (const auto& b : ex->second) add(b);
  for (const auto& c : candidate_base_forms(w)) add(c);
  return out;
}

std::string WordNet::nearest_known(const std::string& word, const std::unordered_set<std::string>& known,
                                   int max_depth) const {
  std::string w = lower(word);
  if (known.count(w)) return w;
  for (const auto& c : candidate_base_forms(w))
    if (known.count(c)) return c;
  // Breadth-first over synsets: depth 0 = the word's own senses.
  std::deque<std::pair<int, int>> queue;
  std::unordered_set<int> seen;
  for (const auto& lemma : lemmas(w)) {
    if (known.count(lemma)) return lemma;
    for (int s : index_.at(lemma))
      if (seen.insert(s).second) queue.emplace_back(s, 0);
  }
  while (!queue.empty()) {
    auto [s, depth] = queue.front();
    queue.pop_front();
    for (const auto& synonym : synsets_[s].words)
      if (known.count(synonym)) return synonym;
    if (depth < max_depth)
      for (int h : synsets_[s].hypernyms)
        if (seen.insert(h).second) queue.emplace_back(h, depth + 1);
  }
  return {};
}

std::unordered_map<std::string, std::string> WordNet::aliases_for(const std::unordered_set<std::string>& known,
                                                                  int max_depth) const {
  std::unordered_map<std::string, std::string> out;
  for (const auto& [lemma, senses] : index_) {
    if (known.count(lemma) || lemma.find('_') != std::string::npos) continue;  // multi-word entries skipped
    std::string target = nearest_known(lemma, known, max_depth);
    if (!target.empty()) out[lemma] = target;
  }
  for (const auto& [inflected, bases] : exceptions_) {
    if (known.count(inflected) || out.count(inflected)) continue;
    for (const auto& b : bases) {
      auto it = out.find(b);
      std::string target = known.count(b) ? b : (it != out.end() ? it->second : "");
      if (!target.empty()) {
        out[inflected] = target;
        break;
      }
    }
  }
  return out;
}

}  // namespace umf
