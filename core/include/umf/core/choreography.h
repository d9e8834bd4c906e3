// The procedural choreography engine: the synthetic text-motion corpus the
// default model is trained on.
//
// Every clip is built from joint rotations driven by parametric controllers
// (gait cycles with foot plants, two-bone IK reaches, look-at, ease curves) on
// a skeleton with its own proportions. Root motion comes from the planted
// foot, so feet do not slide. Single clips chain one to three actions
// ("walks forward, then turns around and waves"); pair scenes place two
// people relative to each other; group scenes (3-10 people) are for
// evaluation only. Each clip carries several captions.
//
// Basic usage:
//   umf::SingleClip clip = umf::generate_single_clip(42);          // random actions
//   umf::PairScene scene = umf::generate_pair_scene(7, 30.0f, "shake hands");
//   umf::CorpusOptions options; options.out_dir = "corpus";
//   umf::CorpusStats stats = umf::synthesize_corpus(options);
//
// Everything is a pure function of the seed: the same seed gives the same
// clips on any number of threads. Generation functions are thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "umf/retarget/kinematics.h"

namespace umf {

// The action vocabulary. Names are lower-case words ("walk backwards").
const std::vector<std::string>& single_action_names();
const std::vector<std::string>& pair_interaction_names();
const std::vector<std::string>& group_activity_names();

// One action of a clip: its name, the limb side it uses ("left", "right",
// "both" or "" when none is named) and its time span in seconds.
struct ActionSegment {
  std::string action;
  std::string side;
  float start = 0.0f;
  float end = 0.0f;
};

struct SingleClip {
  std::vector<ActionSegment> segments;
  RotationMotion motion;              // world frame, starts at the origin facing +Z
  std::vector<std::string> captions;  // 3 or more phrasings, HumanML3D style
};

struct PairScene {
  std::string interaction;
  std::vector<RotationMotion> people;  // 2 people, same frame count, shared world frame
  std::vector<std::vector<ActionSegment>> segments;  // per person
  std::vector<std::string> captions;   // scene descriptions
};

struct GroupScene {
  std::string activity;
  std::vector<RotationMotion> people;  // 3-10 people
  std::vector<std::string> captions;
};

// Seed of clip `index` of a given kind (0 singles, 1 pairs, 2 groups) in a
// corpus generated from `corpus_seed`.
uint64_t clip_seed(uint64_t corpus_seed, int kind, uint64_t index);

// One clip from a seed. An empty `action` picks a random sequence of one to
// three actions; a named action gives a clip of that action alone.
// Throws InvalidArgument for an unknown name.
SingleClip generate_single_clip(uint64_t seed, float fps = 20.0f, const std::string& action = "");
PairScene generate_pair_scene(uint64_t seed, float fps = 30.0f, const std::string& interaction = "");
// people = 0 picks 3-10 at random.
GroupScene generate_group_scene(uint64_t seed, float fps = 30.0f, const std::string& activity = "", int people = 0);

struct CorpusProgress {
  long done = 0;
  long total = 0;
  double elapsed_seconds = 0.0;
};

struct CorpusOptions {
  std::string out_dir;
  uint64_t seed = 1;
  int singles = 20000;
  int pairs = 8000;
  int groups = 200;        // test split: the zero-shot evaluation scenes
  int train_groups = 0;    // further group scenes in the train split, for S-Flow (umf train)
  int threads = 2;
  // Called from worker threads, serialised, every few clips and at the end.
  std::function<void(const CorpusProgress&)> progress;
};

// The caption set that synthesize_corpus writes, recorded in stats.json. Bump it whenever a
// caption string changes, so that a training recipe can tell a corpus with older captions
// (whose motions may be byte for byte the same) from a current one.
constexpr int kCaptionsVersion = 3;  // 3: groups that clap, wave, bow or jump together

struct CorpusStats {
  int captions_version = kCaptionsVersion;
  int singles = 0, pairs = 0, groups = 0, train_groups = 0;
  long single_frames = 0, pair_frames = 0, group_frames = 0;
  std::map<std::string, int> actions;       // action -> clips containing it
  std::map<std::string, int> interactions;  // interaction -> scenes
  std::map<std::string, int> group_activities;
  std::map<std::string, int> split_sizes;   // "humanml3d/train", "interhuman/val", ...
  double seconds = 0.0;                     // wall time of the generation
  std::string to_json() const;
};

// Writes the corpus under options.out_dir:
//   humanml3d/   new_joints, new_joint_vecs, texts (20 fps, canonical),
//                train.txt val.txt test.txt (80/10/10), Mean.npy Std.npy (263-d)
//   interhuman/  motions_processed/person1,2, annots, split/{train,val,test,ignore_list}.txt
//                (30 fps, both people in person 1's canonical frame at frame 0)
//   groups/      the same layout with person1..personN: `groups` scenes in the test
//                split, then `train_groups` more (distinct seeds) in the train split
//   stats.json   the CorpusStats
// Throws InvalidArgument for bad options and umf::Error when writing fails.
CorpusStats synthesize_corpus(const CorpusOptions& options);

}  // namespace umf
