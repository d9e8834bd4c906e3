// WordNet vocabulary widening on Debian's wordnet-base database.
#include <gtest/gtest.h>

#include "umf/core/error.h"
#include "umf/core/wordnet.h"

using namespace umf;

namespace {
const WordNet& wordnet() {
  static WordNet wn = WordNet::load();
  return wn;
}
const std::unordered_set<std::string> kKnown = {"walk", "run", "jump", "wave", "kick", "sit", "person", "hand",
                                                "turn", "punch", "dance", "slowly", "quickly"};
}  // namespace

TEST(WordNet, LemmatisesRegularAndIrregularForms) {
  auto l = wordnet().lemmas("strolled");
  EXPECT_NE(std::find(l.begin(), l.end(), "stroll"), l.end());
  l = wordnet().lemmas("ran");
  EXPECT_NE(std::find(l.begin(), l.end(), "run"), l.end());
  l = wordnet().lemmas("hopping");
  EXPECT_NE(std::find(l.begin(), l.end(), "hop"), l.end());
  EXPECT_GT(wordnet().num_lemmas(), 100000u);
}

TEST(WordNet, UnseenSynonymsReachKnownWords) {
  EXPECT_EQ(wordnet().nearest_known("strolls", kKnown), "walk");
  EXPECT_EQ(wordnet().nearest_known("sprints", kKnown), "run");
  EXPECT_EQ(wordnet().nearest_known("leaps", kKnown), "jump");
  EXPECT_EQ(wordnet().nearest_known("Walking", kKnown), "walk");
  EXPECT_EQ(wordnet().nearest_known("xyzzyq", kKnown), "");
}

TEST(WordNet, AliasTableExcludesKnownWordsAndCoversInflections) {
  auto aliases = wordnet().aliases_for(kKnown);
  EXPECT_EQ(aliases.count("walk"), 0u);
  ASSERT_EQ(aliases.count("saunter"), 1u);
  EXPECT_EQ(aliases.at("saunter"), "walk");
  ASSERT_EQ(aliases.count("ran"), 1u);
  EXPECT_EQ(aliases.at("ran"), "run");
  EXPECT_GT(aliases.size(), 1000u);
}

TEST(WordNet, MissingDatabaseIsAClearError) {
  try {
    WordNet::load("/nonexistent/wordnet");
    FAIL() << "expected DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/wordnet/data.verb"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("wordnet-base"), std::string::npos);
  }
}

TEST(WordNet, CandidateBaseForms) {
  auto c = candidate_base_forms("Waving");
  EXPECT_EQ(c[0], "waving");
  EXPECT_NE(std::find(c.begin(), c.end(), "wave"), c.end());
  c = candidate_base_forms("stepping");
  EXPECT_NE(std::find(c.begin(), c.end(), "step"), c.end());
}
