// The evaluator: contrastive text and motion encoders (InterCLIP-style) that
// embed captions and the motion of one or two people into one L2-normalised
// space. It is trained by the project on the training split of a corpus and
// kept apart from the generator (its own vocabulary, its own weights), so the
// generator never grades itself. The evaluation metrics (FID, R-precision,
// MM Dist, Diversity, MultiModality) are computed on its embeddings.
//
// Motion enters as joint positions, the same way for ground truth and for
// generated scenes: resampled to the evaluator's fps, put in the frame of the
// first person's first pose, cut to the longest window it covers. Two people
// are embedded in both orders and the two embeddings averaged, so a pair's
// embedding does not depend on who is listed first (training draws either
// order).
//
// Torch-free header.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "umf/retarget/kinematics.h"

namespace umf {

struct EvaluatorConfig {
  float fps = 20.0f;
  int max_frames = 200;      // 10 s at 20 fps; longer motion is cut
  int frame_patch = 4;       // frames per motion token
  int max_people = 2;        // one or two people per embedding
  int width = 192;
  int motion_layers = 3;
  int text_layers = 2;
  int heads = 4;
  int ff = 384;
  int embed_dim = 128;
  int text_max_len = 32;
  int vocab_size = 0;        // set from the vocabulary at training time
};

// Row-major [rows x dim] embeddings, each row of unit length.
struct Embeddings {
  int rows = 0;
  int dim = 0;
  std::vector<float> data;
  const float* row(int r) const { return data.data() + static_cast<size_t>(r) * dim; }
};

// One scene's people, as the evaluator sees them.
using PeopleMotion = std::vector<JointMotion>;

class MotionEvaluator {
 public:
  // Throws DataError naming the path for a missing, truncated or foreign file.
  static std::unique_ptr<MotionEvaluator> load(const std::string& path);
  virtual ~MotionEvaluator() = default;

  // Throws InvalidArgument for a scene with no people, more than max_people,
  // or fewer than frame_patch frames.
  virtual Embeddings embed_motions(const std::vector<PeopleMotion>& scenes) const = 0;
  virtual Embeddings embed_texts(const std::vector<std::string>& captions) const = 0;
  virtual EvaluatorConfig config() const = 0;
};

// Where the embedded evaluator lives: $UMF_EVALUATOR if set, else the
// repository's samples/models/umf-evaluator.umfe.
std::string default_evaluator_path();

// Rewrites an old (version 1) evaluator file, a TorchScript archive, in the
// current tensor-file format. Reading the archive runs the code it carries:
// only for files whose origin the user trusts.
void convert_legacy_evaluator(const std::string& in, const std::string& out);

struct EvaluatorTrainOptions {
  // Corpus folders (humanml3d/ and interhuman/ inside) or data-set folders.
  std::vector<std::string> data;
  std::string work_dir;      // checkpoint.pt and loss_evaluator.csv
  std::string out;           // the finished evaluator file
  EvaluatorConfig config;
  int steps = 3000;
  int batch = 64;            // per step; steps alternate single-person and two-person batches
  double lr = 3e-4;
  double weight_decay = 0.01;
  double temperature = 0.07;
  int checkpoint_every = 200;
  int max_clips = -1;        // per data set
  bool resume = false;
  // An evaluator file to start from (its weights, configuration and
  // vocabulary), for a further run on other data or with other options.
  std::string init_from;
  uint64_t seed = 1;
  int threads = 1;
  // (step, total, loss, elapsed seconds); step 0 with total < 0 while loading.
  std::function<void(int, int, double, double)> progress;
  const std::atomic<bool>* stop = nullptr;  // checkpoint and return early when set
};

struct EvaluatorTrainSummary {
  bool finished = false;
  int steps = 0;
  double final_loss = 0.0;
  double seconds = 0.0;
  int single_clips = 0, pair_clips = 0;
};

// Throws InvalidArgument for bad options and DataError for bad data.
EvaluatorTrainSummary train_evaluator(const EvaluatorTrainOptions& options);

}  // namespace umf
