// Word-level vocabulary of the text encoder: lower-cased words, punctuation
// split into tokens of its own, special tokens PAD/UNK/BOS/EOS. Aliases map a
// further word onto a known word's id (how synonyms are folded in). Words it
// does not know are returned to the caller, never dropped silently.
//
// Torch-free.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

namespace umf {

class Vocabulary {
 public:
  static constexpr int64_t kPad = 0, kUnk = 1, kBos = 2, kEos = 3;

  // The special tokens and common punctuation only.
  Vocabulary();

  // Lower-cases and splits: runs of letters, digits and apostrophes form words;
  // every other non-space character is a token of its own.
  static std::vector<std::string> split(const std::string& text);

  // Words of the texts seen at least min_count times, most frequent first,
  // at most max_size entries in all (-1: no limit).
  static Vocabulary build(const std::vector<std::string>& texts, int min_count = 1, int max_size = -1);

  // Adds a word (no-op if known); returns its id.
  int64_t add_word(const std::string& word);
  // Maps `word` onto the id of `known`. Throws InvalidArgument if `known` is unknown.
  void add_alias(const std::string& word, const std::string& known);

  bool contains(const std::string& word) const { return index_.count(word) > 0; }
  // The id of a word, kUnk if unknown.
  int64_t id(const std::string& word) const;
  // The word an id stands for (an alias's target).
  const std::string& word(int64_t id) const { return words_.at(static_cast<size_t>(id)); }
  // Number of ids (the embedding table size the text encoder needs).
  int64_t size() const { return static_cast<int64_t>(words_.size()); }

  struct Encoded {
    std::vector<int64_t> ids;                // BOS, words..., EOS
    std::vector<std::string> unknown_words;  // in order of appearance, each once
  };
  // Encodes a prompt; longer prompts are cut to max_len tokens, EOS kept last.
  Encoded encode(const std::string& text, int max_len) const;

  nlohmann::json to_json() const;
  // Throws nlohmann::json::exception or InvalidArgument on a malformed object.
  static Vocabulary from_json(const nlohmann::json& j);

 private:
  std::vector<std::string> words_;                    // id -> word
  std::unordered_map<std::string, int64_t> index_;    // word or alias -> id
  std::vector<std::pair<std::string, std::string>> aliases_;
};

}  // namespace umf
