// The public entry point to text-to-motion: load a model file once, then
// generate scenes of N people from a prompt. The CLI, the Python binding and
// the Blender add-on all call this.
//
// Basic usage:
//   auto generator = umf::Generator::load("samples/models/umf-default.umf");
//   umf::GenerateParams params = umf::default_generate_params();
//   params.prompt = "two people shake hands";
//   params.agents = 2;
//   umf::Scene scene = generator->generate(params);
//
// Thread safety: one Generator may be used from one thread at a time; use
// one Generator per thread for parallel work. Torch headers are not needed
// to use this header.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "umf/error.h"
#include "umf/retarget/scene.h"

namespace umf {

struct GenerateParams {
  std::string prompt;
  int agents = 1;
  float seconds = 6.0f;
  uint64_t seed = 0;
  int pflow_low_steps = 45;   // P-Flow steps at the low-resolution stage(s)
  int pflow_high_steps = 5;   // P-Flow steps at full resolution
  int sflow_steps = 10;       // S-Flow steps per further agent
  float guidance = 3.0f;      // classifier-free guidance scale of P-Flow, the first person (1 = none)
  float sflow_guidance = 3.0f;  // and of S-Flow, every further person
  // S-Flow evaluates both guidance branches only before this time of its path,
  // in (0, 1]; later steps run the conditional branch and add the last
  // difference of the two. 1: both branches at every step (slower).
  float sflow_guided_until = 0.7f;
  bool use_rk4 = false;       // RK4 instead of Euler (4 evaluations per step)
  // Shift people apart where their trunks or legs overlap (agent_separation.h);
  // false returns the model's placement untouched.
  bool keep_apart = true;
  // Solve every person onto a bone-length-true skeleton (its bone lengths
  // estimated from the decoded joints), with feet planted where the model's
  // contacts say so and light smoothing: the joints are then the forward
  // kinematics of `rotations`, as every exporter would write them. false
  // returns the decoder's joints, whose bones stretch and feet slide.
  bool solve_skeleton = true;
  // Matrix products in bfloat16 (bf16 autocast; the rest in fp32): about
  // twice as fast on a CPU with avx512_bf16, the motion differing from fp32's
  // by rounding (docs/RESULTS.md). Still the same bytes for the same seed.
  bool bf16 = false;
  // fp32 products on weights packed once per model, on first use (oneDNN,
  // packed_linear.h): the same motion up to rounding, faster than libtorch's
  // linear, which repacks the weights on every product. false: libtorch's.
  bool packed_weights = true;
  int threads = 0;            // torch intra-op threads; 0 keeps the current setting
  // Called with (fraction done in [0, 1], stage name). May be empty.
  std::function<void(float, const std::string&)> progress;
  // When set and true, generation stops and throws umf::Cancelled.
  const std::atomic<bool>* cancel = nullptr;
};

GenerateParams default_generate_params();

struct ModelInfo {
  std::string name;
  float fps = 20.0f;
  float min_seconds = 1.0f;
  float max_seconds = 10.0f;
  int max_agents = 10;
  int64_t parameters = 0;
  std::string description;    // the model card's first line
};

class Cancelled : public Error {
 public:
  Cancelled() : Error("generation cancelled") {}
};

class Generator {
 public:
  // Throws DataError naming the path for a missing, truncated or foreign file.
  static std::unique_ptr<Generator> load(const std::string& model_path);
  virtual ~Generator() = default;

  // Algorithm 1 of the paper: one P-Flow pass, agents - 1 S-Flow passes, one
  // batched VAE decode, then joints in one shared world frame. Throws
  // InvalidArgument for an empty prompt, agents outside [1, max_agents] or
  // seconds outside the model's range.
  virtual Scene generate(const GenerateParams& params) = 0;
  // Several scenes in one pass of the networks (much faster per scene than
  // one by one on the CPU). Prompts and seconds may differ; the agent count,
  // budgets and guidance must be the same for all. The noise of the whole
  // batch is drawn from the first scene's seed, so a scene's motion depends
  // on its batch; the first scene's progress and cancel callbacks apply.
  // A batch of one is exactly generate().
  virtual std::vector<Scene> generate_batch(const std::vector<GenerateParams>& batch) = 0;
  virtual ModelInfo info() const = 0;
  // Words of the prompt the model does not know (after alias look-up).
  virtual std::vector<std::string> unknown_words(const std::string& prompt) const = 0;
};

// Where the embedded default model lives: $UMF_MODEL if set, else the
// repository's samples/models/umf-default.umf beside the build.
std::string default_model_path();

}  // namespace umf
