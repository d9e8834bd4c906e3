// A lexicon-based coarse part-of-speech tagger for motion captions. HumanML3D
// stores each caption's tokens as "lemma/TAG" with spaCy's coarse tags; the
// captions use a small vocabulary (people, body parts, motion verbs,
// directions, speeds), so a lexicon plus inflection rules covers them.
#include <cctype>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "umf/core/datasets.h"

namespace umf {
namespace {

using Lexicon = std::unordered_map<std::string, std::string>;

const Lexicon& lexicon() {
  static const Lexicon lex = [] {
    Lexicon l;
    auto add = [&l](const char* tag, std::initializer_list<const char*> words) {
      for (const char* w : words) l.emplace(w, tag);
    };
    add("VERB", {"walk", "jog", "run", "sprint", "step", "sidestep", "turn", "jump", "hop", "skip", "leap", "squat",
                 "sit", "stand", "kneel", "lie", "lay", "crawl", "wave", "clap", "point", "raise", "lift", "lower",
                 "stretch", "bow", "punch", "kick", "throw", "catch", "pick", "grab", "hold", "carry", "put", "place",
                 "dance", "spin", "rotate", "twist", "look", "glance", "stumble", "trip", "fall", "balance", "idle",
                 "shake", "hug", "push", "pull", "dodge", "block", "fight", "follow", "chase", "pass", "hand", "give",
                 "take", "approach", "greet", "argue", "gesture", "help", "circle", "surround", "line", "gather",
                 "move", "go", "come", "get", "bend", "lean", "swing", "reach", "touch", "tap", "stomp", "march",
                 "pace", "stroll", "shuffle", "limp", "climb", "wait", "rest", "stay", "start", "begin", "stop",
                 "continue", "finish", "return", "repeat", "use", "make", "do", "keep", "back", "face", "cross",
                 "extend", "flap", "nod", "salute", "slap", "strike", "hit", "jab", "box", "spar", "swim", "fly",
                 "drink", "eat", "wipe", "scratch", "rub", "open", "close", "drop", "toss", "bounce", "roll", "flip",
                 "land", "crouch", "duck", "wobble", "sway", "rock", "shift", "slide", "perform", "do", "hit",
                 "imitate", "mimic", "pretend", "try", "seem", "appear", "play", "warm", "exercise", "tiptoe",
                 "high-five", "embrace", "bring", "set", "release", "let", "meet", "talk", "show", "dash", "race",
                 "retreat", "bound", "spring", "hurl", "creep", "amble", "settle", "queue", "chat", "say", "remain",
                 "bear", "veer"});
    add("AUX", {"be", "is", "are", "was", "were", "been", "being", "am", "has", "have", "had", "does", "did",
                "can", "could", "will", "would", "should", "may", "might", "must"});
    add("NOUN", {"person", "man", "woman", "people", "someone", "figure", "human", "guy", "lady", "boy", "girl",
                 "child", "body", "arm", "hand", "leg", "foot", "feet", "knee", "elbow", "shoulder", "hip", "head",
                 "neck", "back", "chest", "torso", "waist", "wrist", "ankle", "toe", "finger", "fist", "palm",
                 "thigh", "heel", "side", "step", "circle", "line", "ground", "floor", "air", "object", "ball",
                 "box", "thing", "partner", "friend", "other", "direction", "motion", "movement", "pace", "speed",
                 "time", "position", "place", "spot", "front", "behind", "way", "path", "dance", "kick", "punch",
                 "jump", "turn", "walk", "run", "wave", "bow", "hug", "handshake", "group", "crowd", "pair", "couple",
                 "stance", "pose", "posture", "weight", "balance", "direction", "angle", "degree", "half", "quarter",
                 "round", "lap", "loop", "stair", "chair", "table", "wall", "door", "rope", "stick", "hands", "seat",
                 "applause", "combination", "area", "audience", "colleague", "character", "reverse", "music"});
    add("ADJ", {"left", "right", "slow", "fast", "quick", "rapid", "big", "small", "large", "little", "long",
                "short", "high", "low", "same", "other", "both", "full", "half", "straight", "upright", "wide",
                "narrow", "front", "rear", "forward", "backward", "sideways", "several", "few", "many", "next",
                "first", "second", "third", "last", "final", "happy", "angry", "excited", "tired", "casual",
                "brisk", "steady", "gentle", "strong", "hard", "soft", "light", "heavy", "single", "double",
                "clockwise", "counterclockwise", "anticlockwise", "circular", "diagonal", "random", "slight",
                "together", "each", "another", "dominant", "opposite", "entire", "whole", "normal", "regular"});
    add("ADV", {"slowly", "quickly", "fast", "rapidly", "gently", "forward", "forwards", "backward", "backwards",
                "sideways", "around", "away", "back", "up", "down", "then", "again", "twice", "once", "also",
                "still", "very", "really", "briefly", "together", "apart", "here", "there", "straight", "ahead",
                "afterwards", "finally", "first", "next", "later", "while", "repeatedly", "continuously", "slightly",
                "almost", "just", "only", "quite", "too", "so", "far", "near", "aside", "outward", "inward",
                "upward", "downward", "leftward", "rightward", "clockwise", "counterclockwise", "overhead",
                "high", "low", "hard", "lightly", "carefully", "suddenly", "immediately", "now", "when", "where",
                "how", "all", "about", "over", "across", "along", "off", "out", "in", "on"});
    add("ADP", {"with", "to", "from", "into", "onto", "of", "at", "by", "for", "in", "on", "over", "under", "above",
                "below", "across", "along", "around", "through", "toward", "towards", "behind", "beside", "between",
                "near", "like", "after", "before", "during", "until", "against", "upon", "off", "out", "up",
                "down", "about", "while", "as", "without", "within", "past"});
    add("DET", {"a", "an", "the", "this", "that", "these", "those", "his", "her", "their", "its", "my", "your",
                "our", "some", "any", "each", "every", "no", "another", "all", "both", "either", "neither"});
    add("PRON", {"he", "she", "they", "it", "him", "them", "himself", "herself", "themselves", "itself", "someone",
                 "something", "somebody", "one", "who", "which", "what", "i", "you", "we", "me", "us", "other",
                 "others", "each", "everyone", "anyone", "nothing", "everything"});
    add("NUM", {"zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "eleven",
                "twelve", "twenty", "hundred", "ninety"});
    add("CCONJ", {"and", "or", "but", "nor", "yet", "then"});
    add("SCONJ", {"while", "as", "before", "after", "until", "because", "if", "when", "since", "though", "although"});
    add("PART", {"to", "not", "n't", "'s"});
    return l;
  }();
  return lex;
}

// Tag preferred when a word has several; the lexicon keeps the first one it
// was given, so this fixes the common ambiguous cases explicitly.
const std::unordered_map<std::string, std::string>& preferred() {
  static const std::unordered_map<std::string, std::string> p = {
      {"one", "NUM"},      {"back", "ADV"},      {"forward", "ADV"},    {"backward", "ADV"}, {"sideways", "ADV"},
      {"to", "ADP"},       {"then", "ADV"},      {"while", "SCONJ"},    {"around", "ADP"},   {"up", "ADP"},
      {"down", "ADP"},     {"fast", "ADV"},      {"straight", "ADV"},   {"other", "ADJ"},    {"both", "DET"},
      {"each", "DET"},     {"all", "DET"},       {"together", "ADV"},   {"step", "VERB"},    {"walk", "VERB"},
      {"run", "VERB"},     {"jump", "VERB"},     {"turn", "VERB"},      {"kick", "VERB"},    {"punch", "VERB"},
      {"wave", "VERB"},    {"bow", "VERB"},      {"hug", "VERB"},       {"dance", "VERB"},   {"circle", "VERB"},
      {"line", "NOUN"},    {"hand", "NOUN"},     {"box", "NOUN"},       {"high", "ADJ"},     {"low", "ADJ"},
      {"left", "ADJ"},     {"right", "ADJ"},     {"first", "ADV"},      {"next", "ADV"},     {"half", "ADJ"},
      {"front", "NOUN"},   {"place", "NOUN"},    {"pace", "NOUN"},      {"clockwise", "ADV"},
      {"counterclockwise", "ADV"}, {"someone", "PRON"}, {"in", "ADP"}, {"on", "ADP"}, {"over", "ADP"},
      {"across", "ADP"},   {"along", "ADP"},     {"off", "ADP"},        {"out", "ADP"},      {"about", "ADP"},
      {"as", "SCONJ"},     {"near", "ADP"},      {"behind", "ADP"},     {"hard", "ADV"},     {"face", "VERB"},
      {"balance", "VERB"}, {"rest", "VERB"}};
  return p;
}

const std::unordered_map<std::string, std::string>& irregular() {
  static const std::unordered_map<std::string, std::string> m = {
      {"ran", "run"},     {"sat", "sit"},       {"stood", "stand"},  {"knelt", "kneel"},  {"lay", "lie"},
      {"lain", "lie"},    {"threw", "throw"},   {"thrown", "throw"}, {"caught", "catch"}, {"fell", "fall"},
      {"fallen", "fall"}, {"went", "go"},       {"gone", "go"},      {"came", "come"},    {"took", "take"},
      {"taken", "take"},  {"gave", "give"},     {"given", "give"},   {"held", "hold"},    {"swung", "swing"},
      {"spun", "spin"},   {"leapt", "leap"},    {"shook", "shake"},  {"got", "get"},      {"made", "make"},
      {"did", "do"},      {"done", "do"},       {"feet", "foot"},    {"men", "man"},      {"women", "woman"},
      {"children", "child"}, {"lying", "lie"},  {"struck", "strike"}, {"hit", "hit"},    {"met", "meet"},
      {"brought", "bring"}, {"kept", "keep"},   {"let", "let"},      {"put", "put"},      {"set", "set"},
      {"is", "be"},       {"are", "be"},        {"was", "be"},       {"were", "be"},      {"been", "be"},
      {"am", "be"},       {"being", "be"},      {"has", "have"},     {"had", "have"},     {"does", "do"},
      {"people", "person"}, {"others", "other"}, {"its", "its"},     {"his", "his"},      {"this", "this"},
      {"across", "across"}, {"crosses", "cross"}, {"always", "always"}, {"towards", "towards"},
      {"backwards", "backwards"}, {"forwards", "forwards"}, {"sideways", "sideways"}, {"downstairs", "downstairs"},
      {"upstairs", "upstairs"}, {"lies", "lie"}, {"dies", "die"}, {"ties", "tie"}};
  return m;
}

bool known(const std::string& w) { return lexicon().count(w) > 0; }

// Lemma candidates for an inflected word, most specific first:
// waves -> wave, reaches -> reach, carries -> carry, running -> run,
// waving -> wave, stepped -> step, waved -> wave.
std::string lemma_of(const std::string& w) {
  auto irr = irregular().find(w);
  if (irr != irregular().end()) return irr->second;
  if (known(w)) return w;
  auto ends = [&w](const char* s) {
    std::string suf = s;
    return w.size() > suf.size() + 1 && w.compare(w.size() - suf.size(), suf.size(), suf) == 0;
  };
  auto stem = [&w](size_t cut) { return w.substr(0, w.size() - cut); };
  std::vector<std::string> tries;
  if (ends("ies")) tries.push_back(stem(3) + "y");
  if (ends("es")) tries.push_back(stem(2));
  if (ends("s") && !ends("ss")) tries.push_back(stem(1));
  if (ends("ing")) {
    std::string s = stem(3);
    tries.push_back(s);
    tries.push_back(s + "e");
    if (s.size() > 2 && s[s.size() - 1] == s[s.size() - 2]) tries.push_back(s.substr(0, s.size() - 1));
  }
  if (ends("ied")) tries.push_back(stem(3) + "y");
  if (ends("ed")) {
    std::string s = stem(2);
    tries.push_back(s);
    tries.push_back(s + "e");
    if (s.size() > 2 && s[s.size() - 1] == s[s.size() - 2]) tries.push_back(s.substr(0, s.size() - 1));
  }
  if (ends("ly")) tries.push_back(stem(2));
  for (const auto& t : tries)
    if (known(t) && lexicon().at(t) != "ADV") return t;
  return w;
}

std::string tag_of(const std::string& word, const std::string& lemma, const std::string& next_lemma) {
  if (!word.empty() && std::isdigit(static_cast<unsigned char>(word[0]))) return "NUM";
  // "left/right" describe a limb before a noun ("left hand"), a direction otherwise ("turns left").
  if (lemma == "left" || lemma == "right") {
    auto it = lexicon().find(next_lemma);
    bool before_noun = it != lexicon().end() && (it->second == "NOUN" || next_lemma == "hand" || next_lemma == "side");
    return before_noun ? "ADJ" : "ADV";
  }
  if (word != lemma) {
    // Inflected forms: -ing/-ed/-s of a verb are verbs, plural nouns are nouns.
    auto it = lexicon().find(lemma);
    if (it != lexicon().end()) {
      if (word.size() > 3 && (word.compare(word.size() - 3, 3, "ing") == 0 || word.compare(word.size() - 2, 2, "ed") == 0))
        return it->second == "NOUN" || it->second == "VERB" ? "VERB" : it->second;
      auto pref = preferred().find(lemma);
      if (pref != preferred().end()) return pref->second;
      return it->second;
    }
  }
  auto pref = preferred().find(lemma);
  if (pref != preferred().end()) return pref->second;
  auto it = lexicon().find(lemma);
  if (it != lexicon().end()) return it->second;
  if (word.size() > 4 && word.compare(word.size() - 2, 2, "ly") == 0) return "ADV";
  if (word.size() > 4 && word.compare(word.size() - 3, 3, "ing") == 0) return "VERB";
  return "NOUN";  // spaCy's most frequent tag for unknown open-class words
}

}  // namespace

std::vector<std::string> tag_caption(const std::string& text) {
  // Words: letters, digits, apostrophes and inner hyphens; punctuation is dropped
  // as HumanML3D's token lists do.
  std::vector<std::string> words;
  std::string cur;
  auto flush = [&] {
    while (!cur.empty() && (cur.back() == '-' || cur.back() == '\'')) cur.pop_back();
    if (!cur.empty()) words.push_back(cur);
    cur.clear();
  };
  for (char ch : text) {
    unsigned char c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || ((ch == '-' || ch == '\'') && !cur.empty())) {
      cur += static_cast<char>(std::tolower(c));
    } else {
      flush();
    }
  }
  flush();
  std::vector<std::string> lemmas;
  lemmas.reserve(words.size());
  for (const auto& w : words) lemmas.push_back(lemma_of(w));
  std::vector<std::string> out;
  out.reserve(words.size());
  for (size_t i = 0; i < words.size(); ++i) {
    const std::string next = i + 1 < lemmas.size() ? lemmas[i + 1] : "";
    out.push_back(lemmas[i] + "/" + tag_of(words[i], lemmas[i], next));
  }
  return out;
}

}  // namespace umf
