// Training of the whole UMF model on data sets in the HumanML3D / InterHuman
// formats, stage by stage: the motion VAE, then P-Flow (with the text
// encoder) on single-person and multi-person latents, then S-Flow on pairs.
// AdamW with linear warm-up and cosine decay; one checkpoint file (model,
// optimizer and position) written atomically; resuming continues exactly,
// because every batch and every dropout mask is drawn from (seed, stage, step).
//
// Torch-free header: the CLI includes it without libtorch.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "umf/model/model_config.h"

namespace umf {

struct TrainProgress {
  std::string stage;   // "load", "vae", "latents", "pflow", "sflow"
  int step = 0;
  int total = 0;
  double loss = 0.0;
  std::vector<std::pair<std::string, double>> terms;
  double learning_rate = 0.0;
  double elapsed_seconds = 0.0;
};

struct TrainOptions {
  // Data-set folders (HumanML3D or InterHuman layout) or corpus folders that
  // hold humanml3d/ and interhuman/. Single-person sets get data-set token 0,
  // multi-person sets token 1.
  std::vector<std::string> data;
  std::string work_dir;      // checkpoint.pt and loss_<stage>.csv
  std::string out;           // the finished model file
  std::vector<std::string> stages = {"vae", "pflow", "sflow"};
  UmfConfig config = UmfConfig::default_small();
  int vae_steps = 4000, pflow_steps = 6000, sflow_steps = 4000;
  int vae_batch = 32, flow_batch = 64;
  double vae_lr = 2e-4, flow_lr = 2e-4;
  double weight_decay = 0.01;
  int warmup_steps = 200;
  int min_frames = 40;       // shortest VAE training window
  // Fractions of the VAE steps: geometric loss terms off before the first,
  // ramped linearly to full weight by the second.
  std::pair<double, double> vae_geometric_warmup = {0.15, 0.35};
  int checkpoint_every = 200;
  bool resume = false;
  // A finished model file whose weights, normalisation and vocabulary seed
  // this run: every stage not listed in `stages` is taken from it as trained
  // (the ablations of the paper's Table 5 share one VAE this way). The
  // configuration may change only in parts that the listed stages rebuild.
  // A run that trains P-Flow afresh (without warm_start) trains the text
  // encoder afresh too, and builds its own vocabulary from its captions.
  std::string init_from;
  // With init_from: the listed stages also start from its weights (with a
  // fresh optimizer and schedule) instead of a random initialisation, to
  // train a finished stage further or fine-tune it on other data.
  bool warm_start = false;
  uint64_t seed = 1;
  int threads = 2;
  int max_clips = -1;        // per data set, for quick runs
  // Share of S-Flow batches drawn from the train split of a corpus's groups/
  // folder (scenes of 3+ people, `umf data synth --train-groups`): each such
  // batch gives S-Flow the first 1 to n - 1 people of one scene as its context
  // and the next as its target, as generation does from the second person on.
  // Without group scenes every batch is a pair. The default recipe uses 0.25:
  // against 0.5 it kept handshakes and circles (docs/RESULTS.md, v10).
  double sflow_group_share = 0.25;
  // Share of group batches whose context size is drawn uniformly
  // (draw_group_context_size). At 1 the large contexts spread groups out but
  // the demo's third person lost its wave (docs/RESULTS.md, v11).
  double sflow_uniform_context = 0.0;
  // Fewest earlier people a group batch gives S-Flow as its context. With 2,
  // a context of one person is left to the pairs alone: pairs improve, but a
  // group's second person then stands as close as a pair's (docs/RESULTS.md, v11).
  int sflow_group_min_context = 1;
  // Share of VAE training windows taken from the people of those group
  // scenes. Pairs alone never place anyone more than about 2 m from the
  // first person, so without them a VAE decodes a group's further people
  // (and a newcomer walking up from 3 m away) close to the pair instead.
  double vae_group_share = 0.0;
  // Share of P-Flow training rows taken from the first person of a group
  // scene, with the scene's caption ("two people shake hands, then a third
  // walks up and waves"). Generation hands P-Flow the whole prompt of a group;
  // trained on pairs alone it reads the later clauses as the first person's.
  double pflow_group_share = 0.0;
  // "fp32", or "bf16": each step's forward pass under bf16 autocast (the
  // matrix products in bfloat16; weights, optimizer, layer norms, softmax and
  // losses in fp32). About 2x faster per step on a CPU with avx512_bf16
  // (docs/RESULTS.md). A resumed run keeps the precision it was started with.
  std::string precision = "fp32";
  std::string wordnet_dir = "/usr/share/wordnet";  // empty: no vocabulary widening
  std::function<void(const TrainProgress&)> progress;
  // When set and true the run writes its checkpoint and returns early.
  const std::atomic<bool>* stop = nullptr;
};

struct TrainSummary {
  bool finished = false;     // every requested stage ran all its steps
  std::vector<std::pair<std::string, int>> steps_done;
  std::vector<std::pair<std::string, double>> final_losses;
  double seconds = 0.0;
};

// Throws InvalidArgument for bad options (no data, unknown stage, a work
// folder holding a checkpoint without resume) and DataError for bad data.
TrainSummary train_model(const TrainOptions& options);

// The context size of one S-Flow group batch. Generation gives a scene of n
// people contexts of 1 .. n-1 people, one each (the second person's context
// is the first alone), so the size is drawn from a scene picked at random
// among `sizes` (people per scene, each 3 or more), uniform in
// least_context .. min(n - 1, most_context): small contexts, which every
// group needs, come most often. With `uniform`, every size from least_context
// to the largest scene's n - 1 (at most most_context) comes alike, so that
// the few large scenes train the large contexts as often as the small ones.
// Scenes too small for least_context are not drawn.
int64_t draw_group_context_size(const std::vector<int64_t>& sizes, int64_t least_context, int64_t most_context,
                                bool uniform, std::mt19937_64& rng);

}  // namespace umf
