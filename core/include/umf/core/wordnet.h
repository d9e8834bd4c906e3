// WordNet (Debian's wordnet-base database files) used to widen a model's
// vocabulary at training time: every WordNet word whose synonyms or
// hypernyms reach a word the model knows becomes an alias of that word
// ("strolls" -> stroll -> hypernym walk). The aliases travel in the model
// file, so inference needs no WordNet.
#pragma once

#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

namespace umf {

class WordNet {
 public:
  // Reads index.* data.* and *.exc from dir. Throws DataError naming a missing
  // or malformed file.
  static WordNet load(const std::string& dir = "/usr/share/wordnet");

  // Base forms of a word that WordNet knows, through the exception lists and
  // the detachment rules ("strolled" -> "stroll", "ran" -> "run").
  std::vector<std::string> lemmas(const std::string& word) const;

  // The nearest known word for a word: same word, then synonyms, then
  // hypernyms (up to max_depth links), most frequent sense first. Empty when
  // nothing within reach is known.
  std::string nearest_known(const std::string& word, const std::unordered_set<std::string>& known,
                            int max_depth = 2) const;

  // Aliases for every WordNet lemma that reaches a known word, known words excluded.
  std::unordered_map<std::string, std::string> aliases_for(const std::unordered_set<std::string>& known,
                                                           int max_depth = 2) const;

  size_t num_lemmas() const { return index_.size(); }

 private:
  struct Synset {
    std::vector<std::string> words;
    std::vector<int> hypernyms;  // indices into synsets_
  };
  // lemma -> synset indices in sense order, verbs first, then nouns, adjectives, adverbs.
  std::unordered_map<std::string, std::vector<int>> index_;
  std::unordered_map<std::string, std::vector<std::string>> exceptions_;
  std::vector<Synset> synsets_;
};

// Lower-cases and applies inflection rules without a dictionary, for
// inference-time look-ups in an alias table: returns the word itself and the
// candidate base forms ("waving" -> {"waving", "wave", "wav"}).
std::vector<std::string> candidate_base_forms(const std::string& word);

}  // namespace umf
