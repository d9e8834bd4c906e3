// Readers and writers for the on-disk data sets, HumanML3D and InterHuman,
// exactly in their published formats. Both readers deliver the same unified
// representation: one T x 262 feature matrix per person at the requested fps,
// non-canonical, every further person in person 1's frame.
//
// HumanML3D:   new_joints/ID.npy (T x 22 x 3, 20 fps, canonical),
//              new_joint_vecs/ID.npy (T-1 x 263), texts/ID.txt with lines
//              `caption#word/POS word/POS ...#start#end`, train.txt val.txt
//              test.txt, Mean.npy Std.npy; IDs starting with M are mirrors.
// InterHuman:  motions_processed/person1/ID.npy, person2/ID.npy (T x 262, 30 fps),
//              annots/ID.txt (one description per line),
//              split/train.txt val.txt test.txt ignore_list.txt.
//              Group scenes use the same layout with person3 .. personN.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "umf/core/npy.h"
#include "umf/retarget/kinematics.h"

namespace umf {

// One caption of a HumanML3D clip. start/end in seconds; 0/0 means the whole clip.
struct Caption {
  std::string text;
  std::vector<std::string> tokens;  // "word/POS"
  float start = 0.0f;
  float end = 0.0f;
};

// A clip in the unified representation.
struct MotionClip {
  std::string id;
  std::string source;               // "humanml3d", "interhuman" (pairs and groups)
  float fps = 30.0f;
  std::vector<FloatArray> people;   // T x 262 each, same T for all people
  std::vector<Caption> captions;
  bool mirrored = false;            // HumanML3D M-prefixed copy
  int num_frames() const { return people.empty() ? 0 : static_cast<int>(people[0].rows()); }
};

struct LoadOptions {
  std::string split = "train";      // train | val | test | all
  float fps = 30.0f;                // model fps; clips are resampled to it
  bool include_mirrored = true;     // HumanML3D M-prefixed copies
  int max_clips = -1;               // -1: all
  float min_seconds = 0.0f;         // shorter clips (or caption segments) are skipped
  float max_seconds = 1e9f;         // longer clips are cut
  // Called with (done, total) while loading.
  std::function<void(int, int)> progress;
};

// IDs listed in a split file, one per line (blank lines ignored).
std::vector<std::string> read_split(const std::string& path);
// Parses HumanML3D caption lines; throws DataError naming the file and line.
std::vector<Caption> read_humanml3d_captions(const std::string& path);

std::vector<MotionClip> load_humanml3d(const std::string& root, const LoadOptions& options = {});
std::vector<MotionClip> load_interhuman(const std::string& root, const LoadOptions& options = {});
// The frame rate a data set is stored at: 20 fps (HumanML3D) or 30 fps (InterHuman).
float native_fps(const std::string& root);
// The data-set folders of the given folders: a corpus folder gives its
// humanml3d/ and interhuman/ (in that order), any other folder stands for
// itself. Throws DataError naming a folder that does not exist.
std::vector<std::string> corpus_data_sets(const std::vector<std::string>& folders);
// Detects the format from the folder layout (new_joints/ vs motions_processed/).
std::vector<MotionClip> load_dataset(const std::string& root, const LoadOptions& options = {});

// Writers, used by the synthetic corpus. Files are written atomically.
// A canonical single-person motion at 20 fps: new_joints, new_joint_vecs, texts.
void write_humanml3d_clip(const std::string& root, const std::string& id, const JointMotion& motion,
                          const std::vector<Caption>& captions);
// People as T x 262 matrices at 30 fps in person 1's frame; one description per line.
void write_interhuman_scene(const std::string& root, const std::string& id, const std::vector<FloatArray>& people,
                            const std::vector<std::string>& descriptions);
// Writes a split file (one ID per line).
void write_split(const std::string& path, const std::vector<std::string>& ids);
// Part-of-speech tokens "word/POS" for a caption, HumanML3D style (lower-case
// words, spaCy-like coarse tags from a lexicon of motion vocabulary).
std::vector<std::string> tag_caption(const std::string& text);

}  // namespace umf
