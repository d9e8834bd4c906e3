#include "umf/model/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <unordered_set>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/wordnet.h"
#include "umf/core/seed_mix.h"
#include "umf/model/bf16_autocast.h"
#include "umf/model/latent_stats.h"
#include "umf/model/model_file.h"

namespace umf {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

const std::vector<std::string> kStageOrder = {"vae", "pflow", "sflow"};

// One person's motion in one clip, normalised, ready for batching.
struct Sequence {
  torch::Tensor features;  // [T, 262] normalised
  int clip = 0;
  int person = 0;
  int dataset = 0;         // 0 single-person, 1 multi-person
};

struct Corpus {
  std::vector<Sequence> sequences;
  std::vector<std::vector<std::string>> captions;   // per clip
  std::vector<std::vector<int>> clip_sequences;     // per clip: its sequences in person order
  NormalizationStats stats;
  // Group scenes of 3+ people, for S-Flow and, when asked, VAE windows (kept
  // apart so that P-Flow, the vocabulary and the statistics see exactly the other data).
  std::vector<std::vector<torch::Tensor>> group_people;  // per scene: [T, 262] normalised, per person
  std::vector<std::vector<std::string>> group_captions;   // per scene
};

// A data-set folder, or a corpus folder holding humanml3d/ and interhuman/.
std::vector<std::pair<std::string, int>> data_sources(const std::vector<std::string>& folders) {
  std::vector<std::pair<std::string, int>> out;
  for (const auto& f : folders) {
    if (!fs::is_directory(f)) throw DataError(f, "no such data folder");
    bool corpus = false;
    for (const auto& [name, token] : std::vector<std::pair<std::string, int>>{{"humanml3d", 0}, {"interhuman", 1}}) {
      if (fs::is_directory(fs::path(f) / name)) {
        out.emplace_back((fs::path(f) / name).string(), token);
        corpus = true;
      }
    }
    if (!corpus) out.emplace_back(f, fs::is_directory(fs::path(f) / "motions_processed") ? 1 : 0);
  }
  return out;
}

// Independent streams per (seed, stage, step).
uint64_t mix(uint64_t a, uint64_t b) { return mix_seed(a, b); }

uint64_t step_seed(uint64_t seed, const std::string& stage, int step) {
  uint64_t s = seed;
  for (char c : stage) s = mix(s, static_cast<uint64_t>(c));
  return mix(s, static_cast<uint64_t>(step));
}

torch::Tensor to_tensor(const FloatArray& a) {
  return torch::from_blob(const_cast<float*>(a.data.data()), {a.shape[0], a.shape[1]}, torch::kFloat32).clone();
}

LoadOptions training_load_options(const TrainOptions& o) {
  LoadOptions load;
  load.split = "train";
  load.fps = o.config.fps;
  load.max_clips = o.max_clips;
  load.min_seconds = std::max(2.0f, static_cast<float>(o.min_frames) / o.config.fps);
  load.max_seconds = static_cast<float>(o.config.max_frames) / o.config.fps;
  return load;
}

// A person's features cut to the model's longest window and normalised.
torch::Tensor training_features(FloatArray f, const UmfConfig& config, const NormalizationStats& stats) {
  if (f.rows() > config.max_frames) {
    f.shape[0] = config.max_frames;
    f.data.resize(static_cast<size_t>(f.shape[0] * f.shape[1]));
  }
  if (config.root_relative_positions) to_root_relative(f);
  stats.normalize(f);
  return to_tensor(f);
}

bool stage_listed(const TrainOptions& o, const std::string& stage) {
  return std::find(o.stages.begin(), o.stages.end(), stage) != o.stages.end();
}
bool sflow_reads_groups(const TrainOptions& o) { return o.sflow_group_share > 0.0 && stage_listed(o, "sflow"); }
bool vae_reads_groups(const TrainOptions& o) { return o.vae_group_share > 0.0 && stage_listed(o, "vae"); }
bool pflow_reads_groups(const TrainOptions& o) { return o.pflow_group_share > 0.0 && stage_listed(o, "pflow"); }
bool flows_read_groups(const TrainOptions& o) { return sflow_reads_groups(o) || pflow_reads_groups(o); }

// The train split of every corpus folder's groups/ (empty when there is none).
void load_group_scenes(const TrainOptions& o, Corpus& corpus) {
  for (const auto& f : o.data) {
    const fs::path folder = fs::path(f) / "groups";
    if (!fs::is_directory(folder) || read_split((folder / "split" / "train.txt").string()).empty()) continue;
    for (auto& scene : load_dataset(folder.string(), training_load_options(o))) {
      if (scene.people.size() < 3 || scene.num_frames() < 2) continue;
      std::vector<torch::Tensor> people;
      for (auto& person : scene.people) people.push_back(training_features(std::move(person), o.config, corpus.stats));
      std::vector<std::string> texts;
      for (const auto& cap : scene.captions)
        if (!cap.text.empty()) texts.push_back(cap.text);
      corpus.group_people.push_back(std::move(people));
      corpus.group_captions.push_back(std::move(texts));
    }
  }
}

Corpus load_corpus(const TrainOptions& o, const NormalizationStats* known_stats) {
  Corpus corpus;
  std::vector<MotionClip> clips;
  std::vector<int> clip_dataset;
  for (const auto& [path, token] : data_sources(o.data)) {
    LoadOptions load = training_load_options(o);
    if (o.progress)
      load.progress = [&, path = path](int done, int total) {
        TrainProgress p;
        p.stage = "load";
        p.step = done;
        p.total = total;
        o.progress(p);
      };
    auto loaded = load_dataset(path, load);
    for (auto& c : loaded) {
      if (c.people.empty() || c.num_frames() < 2) continue;
      clips.push_back(std::move(c));
      clip_dataset.push_back(token);
    }
  }
  if (clips.empty()) throw InvalidArgument("no training clips found in the given data folders");

  if (known_stats) {
    corpus.stats = *known_stats;
  } else {
    std::vector<FloatArray> all;
    for (const auto& c : clips)
      for (const auto& p : c.people) {
        all.push_back(p);
        if (o.config.root_relative_positions) to_root_relative(all.back());
      }
    corpus.stats = compute_normalization(all);
  }
  corpus.clip_sequences.resize(clips.size());
  for (size_t c = 0; c < clips.size(); ++c) {
    std::vector<std::string> texts;
    for (const auto& cap : clips[c].captions)
      if (!cap.text.empty()) texts.push_back(cap.text);
    corpus.captions.push_back(texts);
    for (size_t k = 0; k < clips[c].people.size(); ++k) {
      corpus.clip_sequences[c].push_back(static_cast<int>(corpus.sequences.size()));
      // Moved, not copied: the clip's arrays are dropped right after.
      corpus.sequences.push_back({training_features(std::move(clips[c].people[k]), o.config, corpus.stats),
                                  static_cast<int>(c), static_cast<int>(k), clip_dataset[c]});
    }
    clips[c].people.clear();  // the tensors hold the data now
    clips[c].people.shrink_to_fit();
  }
  if (flows_read_groups(o) || vae_reads_groups(o)) load_group_scenes(o, corpus);
  return corpus;
}

// From the captions that train the text encoder (through P-Flow): a group
// scene's too ("a third walks up") when P-Flow reads them. A word only S-Flow
// read would keep its random embedding.
Vocabulary build_vocabulary(const Corpus& corpus, const TrainOptions& o) {
  std::vector<std::string> texts;
  for (const auto& caps : corpus.captions) texts.insert(texts.end(), caps.begin(), caps.end());
  if (pflow_reads_groups(o))
    for (const auto& caps : corpus.group_captions) texts.insert(texts.end(), caps.begin(), caps.end());
  Vocabulary vocab = Vocabulary::build(texts, 1, o.config.vocab_size);
  if (!o.wordnet_dir.empty() && fs::is_directory(o.wordnet_dir)) {
    WordNet wn = WordNet::load(o.wordnet_dir);
    std::unordered_set<std::string> known;
    for (int64_t i = 0; i < vocab.size(); ++i) {
      const std::string& w = vocab.word(i);
      if (w.size() > 2 && std::isalpha(static_cast<unsigned char>(w[0]))) known.insert(w);
    }
    for (const auto& [alias, target] : wn.aliases_for(known))
      if (!vocab.contains(alias)) vocab.add_alias(alias, target);
  }
  return vocab;
}

double learning_rate(double base, int step, int total, int warmup) {
  if (step < warmup) return base * (step + 1) / warmup;
  double progress = static_cast<double>(step - warmup) / std::max(1, total - warmup);
  return base * 0.5 * (1.0 + std::cos(M_PI * std::min(1.0, progress)));
}

void set_learning_rate(torch::optim::AdamW& opt, double lr) {
  for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
}

// The loss log of a stage, cut back to the checkpointed step when resuming.
class LossLog {
 public:
  LossLog(const std::string& path, const std::vector<std::string>& columns, int resume_after) : path_(path) {
    std::vector<std::string> kept;
    if (resume_after >= 0 && fs::exists(path)) {
      std::ifstream in(path);
      std::string line;
      while (std::getline(in, line)) {
        if (kept.empty()) {
          kept.push_back(line);  // header
          continue;
        }
        if (std::stoi(line.substr(0, line.find(','))) <= resume_after) kept.push_back(line);
      }
    }
    out_.open(path, std::ios::trunc);
    if (!out_) throw DataError(path, "cannot write the loss log");
    if (kept.empty()) {
      out_ << "step";
      for (const auto& c : columns) out_ << "," << c;
      out_ << ",lr,elapsed_s\n";
    } else {
      for (const auto& l : kept) out_ << l << "\n";
    }
    out_.flush();
  }
  void write(int step, const std::vector<double>& values, double lr, double elapsed) {
    out_ << step;
    for (double v : values) out_ << "," << v;
    out_ << "," << lr << "," << elapsed << "\n";
    out_.flush();
  }

 private:
  std::string path_;
  std::ofstream out_;
};

struct RunState {
  std::string stage;            // stage in progress ("" when between stages)
  int step = 0;                 // next step of that stage
  std::vector<std::string> completed;
  ModelMetadata metadata;
  LatentStats latents;
  double seconds = 0.0;         // training time spent before this run
};

nlohmann::json state_to_json(const RunState& s) {
  return {{"stage", s.stage},
          {"step", s.step},
          {"completed", s.completed},
          {"config", s.metadata.config},
          {"normalization", {{"mean", s.metadata.stats.mean}, {"std", s.metadata.stats.std}}},
          {"vocabulary", s.metadata.vocabulary.to_json()},
          {"latents", s.latents.to_json()},
          {"training", s.metadata.training},
          {"seconds", s.seconds}};
}

RunState state_from_json(const nlohmann::json& j) {
  RunState s;
  s.stage = j.at("stage").get<std::string>();
  s.step = j.at("step").get<int>();
  s.completed = j.at("completed").get<std::vector<std::string>>();
  s.metadata.config = j.at("config").get<UmfConfig>();
  s.metadata.stats.mean = j.at("normalization").at("mean").get<std::vector<float>>();
  s.metadata.stats.std = j.at("normalization").at("std").get<std::vector<float>>();
  s.metadata.vocabulary = Vocabulary::from_json(j.at("vocabulary"));
  s.latents = LatentStats::from_json(j.at("latents"));
  s.metadata.training = j.at("training");
  s.seconds = j.at("seconds").get<double>();
  return s;
}

void save_checkpoint(const std::string& path, UmfModel& model, torch::optim::Optimizer* optimizer,
                     const RunState& state) {
  torch::serialize::OutputArchive archive, weights, opt;
  model->save(weights);
  archive.write("model", weights);
  if (optimizer) {
    optimizer->save(opt);
    archive.write("optimizer", opt);
  }
  archive.write("state", c10::IValue(state_to_json(state).dump()));
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_file_atomic(path, bytes.str());
}

// Reads the state; fills the model weights and, when present, the optimizer.
RunState read_checkpoint_state(const std::string& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error&) {
    throw DataError(path, "checkpoint is not readable (truncated or foreign file)");
  }
  c10::IValue state;
  if (!archive.try_read("state", state) || !state.isString()) throw DataError(path, "checkpoint has no training state");
  try {
    return state_from_json(nlohmann::json::parse(state.toStringRef()));
  } catch (const std::exception& e) {
    throw DataError(path, std::string("checkpoint state is malformed: ") + e.what());
  }
}

void load_checkpoint_weights(const std::string& path, UmfModel& model, torch::optim::Optimizer* optimizer) {
  torch::serialize::InputArchive archive, weights, opt;
  archive.load_from(path);
  if (!archive.try_read("model", weights)) throw DataError(path, "checkpoint has no model weights");
  model->load(weights);
  if (optimizer && archive.try_read("optimizer", opt)) optimizer->load(opt);
  // Tensors read from an archive may sit at any alignment, and the BLAS picks
  // kernels (and so rounding) by alignment: fresh copies make a resumed run
  // compute bit for bit what the uninterrupted run computes.
  torch::NoGradGuard no_grad;
  for (auto& p : model->parameters()) p.set_data(p.detach().clone());
  for (auto& b : model->buffers()) b.set_data(b.detach().clone());
  if (!optimizer) return;
  for (auto& [key, state] : optimizer->state()) {
    auto* adam = dynamic_cast<torch::optim::AdamWParamState*>(state.get());
    if (!adam) continue;
    adam->exp_avg(adam->exp_avg().clone());
    adam->exp_avg_sq(adam->exp_avg_sq().clone());
    if (adam->max_exp_avg_sq().defined()) adam->max_exp_avg_sq(adam->max_exp_avg_sq().clone());
  }
}

// Copies the weights of `from` into `to`, name by name; throws InvalidArgument
// naming the first tensor whose shape differs or that `from` lacks.
void copy_module_weights(torch::nn::Module& to, const torch::nn::Module& from, const std::string& what) {
  torch::NoGradGuard no_grad;
  auto source = from.named_parameters();
  auto source_buffers = from.named_buffers();
  auto copy = [&](const std::string& name, torch::Tensor& dst, const torch::Tensor* src) {
    if (!src || !src->sizes().equals(dst.sizes()))
      throw InvalidArgument("the initial model's " + what + " does not fit this configuration (" + name +
                            "): train that stage too, or keep its sizes");
    dst.copy_(*src);
  };
  for (auto& p : to.named_parameters()) copy(p.key(), p.value(), source.find(p.key()));
  for (auto& b : to.named_buffers()) copy(b.key(), b.value(), source_buffers.find(b.key()));
}

void copy_stage_weights(const std::string& stage, const LoadedModel& init, UmfModel& model) {
  if (stage == "vae") copy_module_weights(*model->vae, *init.model->vae, "VAE");
  if (stage == "pflow") {
    copy_module_weights(*model->text, *init.model->text, "text encoder");
    copy_module_weights(*model->pflow, *init.model->pflow, "P-Flow");
  }
  if (stage == "sflow") copy_module_weights(*model->sflow, *init.model->sflow, "S-Flow");
}

// Takes every stage not being trained from a finished model (--init-from),
// and with --warm-start the starting weights of the listed ones too.
// Later stages are trained on what earlier ones give (the VAE's latents,
// P-Flow's text encoder), so only stages after every retrained one may be
// retrained: copying S-Flow between a retrained P-Flow and a retrained VAE
// is refused. Stages after the last listed one are left out of the result:
// retraining the VAE of a finished model gives a VAE, not stale flows.
void initialise_from_model(const TrainOptions& o, const LoadedModel& init, RunState& state, UmfModel& model) {
  std::vector<std::string> source_done;
  if (init.metadata.training.contains("completed")) source_done = init.metadata.training["completed"].get<std::vector<std::string>>();
  bool retrained_before = false;
  size_t last_listed = 0;
  for (size_t i = 0; i < kStageOrder.size(); ++i)
    if (stage_listed(o, kStageOrder[i])) last_listed = i;
  for (size_t i = 0; i < kStageOrder.size(); ++i) {
    const std::string& stage = kStageOrder[i];
    const bool in_source = std::find(source_done.begin(), source_done.end(), stage) != source_done.end();
    if (stage_listed(o, stage)) {
      retrained_before = true;
      if (!o.warm_start) continue;
      if (!in_source)
        throw InvalidArgument("--warm-start: " + o.init_from + " has no trained " + stage + " stage to start from");
      copy_stage_weights(stage, init, model);
      continue;
    }
    if (i > last_listed) continue;  // the run ends before it
    if (retrained_before)
      throw InvalidArgument("--init-from: the " + stage + " stage depends on a stage this run retrains; list it in --stages too");
    if (!in_source)
      throw InvalidArgument("--init-from: " + o.init_from + " has no trained " + stage + " stage to take");
    copy_stage_weights(stage, init, model);
    state.completed.push_back(stage);
    if (init.metadata.training.contains(stage)) state.metadata.training[stage] = init.metadata.training[stage];
  }
  state.metadata.training["init_from"] = o.init_from;
  if (o.warm_start) state.metadata.training["warm_start"] = true;
  // The copied flows were trained on the source's latent statistics.
  if (!stage_listed(o, "vae") && init.metadata.training.contains("latents"))
    state.latents = LatentStats::from_json(init.metadata.training["latents"]);
}

// One person of a group scene: a scene, then a person in it, drawn uniformly.
const torch::Tensor& group_person(const Corpus& corpus, std::mt19937_64& rng) {
  const auto& scene = corpus.group_people[std::uniform_int_distribution<size_t>(0, corpus.group_people.size() - 1)(rng)];
  return scene[std::uniform_int_distribution<size_t>(0, scene.size() - 1)(rng)];
}

// A batch of VAE windows: x [B, L, 262], valid [B, L], and how many of them
// came from group scenes. With a group share, each window comes with that
// probability from one person of a group scene.
std::tuple<torch::Tensor, torch::Tensor, int> vae_batch(const Corpus& corpus, int batch, int min_frames,
                                                        int max_frames, double group_share, std::mt19937_64& rng) {
  std::vector<torch::Tensor> windows;
  int group_windows = 0;
  int64_t longest = 0;
  std::uniform_int_distribution<size_t> pick(0, corpus.sequences.size() - 1);
  const bool groups = group_share > 0.0 && !corpus.group_people.empty();
  for (int b = 0; b < batch; ++b) {
    // No extra draw without groups: runs without them stay what they were.
    const bool from_group = groups && std::bernoulli_distribution(group_share)(rng);
    group_windows += from_group;
    const auto& seq = from_group ? group_person(corpus, rng) : corpus.sequences[pick(rng)].features;
    int64_t T = seq.size(0);
    int64_t lo = std::min<int64_t>(min_frames, T), hi = std::min<int64_t>(max_frames, T);
    int64_t L = std::uniform_int_distribution<int64_t>(lo, hi)(rng);
    // Windows start at the clip's first frame, where the features are
    // canonical (root at the origin, facing +Z): that is what the flows'
    // latents encode, and absolute positions elsewhere would carry arbitrary offsets.
    windows.push_back(seq.narrow(0, 0, L));
    longest = std::max(longest, L);
  }
  auto x = torch::zeros({batch, longest, windows[0].size(1)});
  auto valid = torch::zeros({batch, longest}, torch::kBool);
  for (int b = 0; b < batch; ++b) {
    int64_t L = windows[b].size(0);
    x[b].narrow(0, 0, L).copy_(windows[b]);
    valid[b].narrow(0, 0, L).fill_(true);
  }
  return {x, valid, group_windows};
}

// Encodes every sequence to its latent mean, in batches of similar length.
torch::Tensor encode_all(UmfModel& model, const std::vector<torch::Tensor>& sequences, const TrainOptions& o) {
  torch::NoGradGuard no_grad;
  model->vae->eval();
  const int64_t n = static_cast<int64_t>(sequences.size());
  std::vector<int64_t> order(n);
  for (int64_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](int64_t a, int64_t b) { return sequences[a].size(0) < sequences[b].size(0); });
  auto latents = torch::zeros({n, o.config.latent_tokens, o.config.latent_dim});
  const int64_t batch = 32;
  for (int64_t i = 0; i < n; i += batch) {
    int64_t m = std::min(batch, n - i);
    int64_t longest = sequences[order[i + m - 1]].size(0);
    auto x = torch::zeros({m, longest, o.config.feature_dim});
    auto valid = torch::zeros({m, longest}, torch::kBool);
    for (int64_t k = 0; k < m; ++k) {
      const auto& f = sequences[order[i + k]];
      x[k].narrow(0, 0, f.size(0)).copy_(f);
      valid[k].narrow(0, 0, f.size(0)).fill_(true);
    }
    auto mu = model->vae->encode(x, valid).mu;
    for (int64_t k = 0; k < m; ++k) latents[order[i + k]].copy_(mu[k]);
    if (o.progress) {
      TrainProgress p;
      p.stage = "latents";
      p.step = static_cast<int>(i + m);
      p.total = static_cast<int>(n);
      o.progress(p);
    }
  }
  model->vae->train();
  return latents;
}

// One of a clip's captions, drawn uniformly ("" when it has none).
std::vector<int64_t> one_caption_ids(const std::vector<std::string>& caps, const Vocabulary& vocab, int max_len,
                                     std::mt19937_64& rng) {
  std::string text = caps.empty() ? "" : caps[std::uniform_int_distribution<size_t>(0, caps.size() - 1)(rng)];
  return vocab.encode(text, max_len).ids;
}

torch::Tensor caption_ids(const std::vector<std::vector<std::string>>& captions, const Vocabulary& vocab,
                          const std::vector<int>& clips, int max_len, std::mt19937_64& rng) {
  std::vector<std::vector<int64_t>> ids;
  for (int c : clips) ids.push_back(one_caption_ids(captions[c], vocab, max_len, rng));
  return batch_token_ids(ids);
}

// The VAE loss weights at `step`: the geometric terms (metres) are off for the
// first `warmup.first` of the steps and reach their configured weights at
// `warmup.second`. From the first step they pull the decoder towards one static,
// well-formed mean pose before it has learned to read z, and the latent
// collapses (measured: the reconstruction stalls and z stops varying across clips).
UmfConfig geometric_warmup(const UmfConfig& config, int step, int total, std::pair<double, double> warmup) {
  const double progress = static_cast<double>(step) / std::max(1, total);
  const double span = std::max(1e-9, warmup.second - warmup.first);
  const double ramp = std::clamp((progress - warmup.first) / span, 0.0, 1.0);
  UmfConfig c = config;
  c.lambda_velocity *= ramp;
  c.lambda_foot *= ramp;
  c.lambda_bone *= ramp;
  c.lambda_pose *= ramp;
  return c;
}

// Most earlier people one group batch can give S-Flow: the largest scene's
// n - 1, within the context adapter's agent embedding.
int64_t most_group_context(const std::vector<int64_t>& people_per_scene, int max_agents) {
  int64_t largest = 0;
  for (int64_t n : people_per_scene) largest = std::max(largest, n);
  return std::min<int64_t>(largest - 1, max_agents);
}

at::Generator torch_generator(uint64_t seed) { return at::make_generator<at::CPUGeneratorImpl>(seed); }

// Every training step allocates and frees the same activation and gradient
// buffers, many above glibc's default 128 KiB mmap threshold. Left alone, each
// is a fresh mmap whose pages the kernel zeroes on first touch, and the heap
// is trimmed back after every step: in S-Flow a fifth of the process time was
// system time. Buffers up to 32 MiB (glibc's largest threshold) from the heap,
// and a heap that keeps up to 1 GiB free, made an S-Flow step 1.9x faster with
// bit-identical losses (docs/RESULTS.md, "Training speed"). It is process-wide
// and stays set: a process that trains spends its life training.
void keep_training_buffers_on_the_heap() {
#ifdef __GLIBC__
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
}

}  // namespace

int64_t draw_group_context_size(const std::vector<int64_t>& sizes, int64_t least_context, int64_t most_context,
                                bool uniform, std::mt19937_64& rng) {
  if (sizes.empty() || most_context < 1) throw InvalidArgument("group batches need a scene of 3 people or more");
  if (*std::min_element(sizes.begin(), sizes.end()) < 3)
    throw InvalidArgument("a group scene for S-Flow has 3 people or more");
  if (least_context < 1) throw InvalidArgument("a group batch's context holds 1 person or more");
  std::vector<int64_t> large_enough;  // scenes with a person after least_context others
  for (int64_t n : sizes)
    if (n - 1 >= least_context) large_enough.push_back(n);
  if (large_enough.empty() || least_context > most_context)
    throw InvalidArgument("no group scene has more than " + std::to_string(least_context) +
                          " people within the model's agents, for a context of " + std::to_string(least_context));
  const int64_t n = uniform ? *std::max_element(large_enough.begin(), large_enough.end())
                            : large_enough[std::uniform_int_distribution<size_t>(0, large_enough.size() - 1)(rng)];
  return std::uniform_int_distribution<int64_t>(least_context, std::min(n - 1, most_context))(rng);
}

// Counts, sizes and rates that would crash a step (a batch of 0), divide by
// zero (a checkpoint every 0 steps) or mean nothing (negative steps).
static void check_counts(const TrainOptions& o) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw InvalidArgument(what);
  };
  for (const auto& [steps, name] : {std::pair{o.vae_steps, "VAE"}, std::pair{o.pflow_steps, "P-Flow"},
                                    std::pair{o.sflow_steps, "S-Flow"}})
    require(steps >= 0 && steps <= 10'000'000, std::string(name) + " steps must lie in 0-10,000,000, got " +
                                                   std::to_string(steps));
  require(o.vae_batch >= 1 && o.vae_batch <= 4096, "the VAE batch must lie in 1-4096, got " + std::to_string(o.vae_batch));
  require(o.flow_batch >= 1 && o.flow_batch <= 4096,
          "the flow batch must lie in 1-4096, got " + std::to_string(o.flow_batch));
  require(o.checkpoint_every >= 1, "checkpoints must come every 1 or more steps, got " + std::to_string(o.checkpoint_every));
  require(o.warmup_steps >= 0 && o.min_frames >= 2, "warm-up steps must be 0 or more and windows 2 frames or more");
  for (const auto& [lr, name] : {std::pair{o.vae_lr, "VAE"}, std::pair{o.flow_lr, "flow"}})
    require(lr > 0.0 && lr <= 1.0, std::string("the ") + name + " learning rate must lie in (0, 1]");
  require(o.weight_decay >= 0.0 && o.weight_decay <= 1.0, "weight decay must lie in [0, 1]");
  require(o.threads >= 0 && o.threads <= 256, "threads must lie in 0-256, got " + std::to_string(o.threads));
}

TrainSummary train_model(const TrainOptions& o) {
  const auto run_start = Clock::now();
  if (o.data.empty()) throw InvalidArgument("no training data given");
  if (o.work_dir.empty()) throw InvalidArgument("no work folder given for checkpoints");
  if (o.out.empty()) throw InvalidArgument("no output model path given");
  for (const auto& s : o.stages)
    if (std::find(kStageOrder.begin(), kStageOrder.end(), s) == kStageOrder.end())
      throw InvalidArgument("unknown training stage '" + s + "' (expected vae, pflow or sflow)");
  o.config.validate();
  const std::string checkpoint = (fs::path(o.work_dir) / "checkpoint.pt").string();
  if (fs::exists(checkpoint) && !o.resume)
    throw InvalidArgument(checkpoint + " exists: pass --resume to continue it, or choose another work folder");
  if (o.resume && !fs::exists(checkpoint)) throw InvalidArgument(checkpoint + " does not exist: nothing to resume");
  if (o.warm_start && o.init_from.empty()) throw InvalidArgument("--warm-start needs --init-from: the model to start from");
  for (const auto& [share, what] : {std::pair{o.sflow_group_share, "S-Flow group share"},
                                    std::pair{o.vae_group_share, "VAE group share"},
                                    std::pair{o.pflow_group_share, "P-Flow group share"},
                                    std::pair{o.sflow_uniform_context, "S-Flow uniform context share"}})
    if (!(share >= 0.0 && share <= 1.0)) throw InvalidArgument(std::string("the ") + what + " must be in [0, 1]");
  if (o.sflow_group_min_context < 1)
    throw InvalidArgument("the S-Flow group batches' fewest context people must be 1 or more");
  if (o.precision != "fp32" && o.precision != "bf16")
    throw InvalidArgument("unknown precision '" + o.precision + "' (expected fp32 or bf16)");
  check_counts(o);
  // The work folder is created below with its parents, so the model may go
  // into any of them.
  auto folder = [](const fs::path& p) {
    const fs::path n = fs::absolute(p).lexically_normal();
    return n.has_filename() ? n : n.parent_path();
  };
  const fs::path out_folder = folder(fs::absolute(o.out).parent_path());
  const std::string work = folder(o.work_dir).string() + "/";
  if (!fs::is_directory(out_folder) && work.rfind(out_folder.string() + "/", 0) != 0)
    throw InvalidArgument("the folder of --out (" + out_folder.string() + ") does not exist: nothing would be written "
                          "after the training");
  if (o.threads > 0) torch::set_num_threads(o.threads);
  keep_training_buffers_on_the_heap();

  RunState state;
  bool resuming = o.resume;
  if (resuming) state = read_checkpoint_state(checkpoint);

  // A run seeded by another model keeps that model's normalisation and
  // vocabulary: its VAE and text encoder were trained with them.
  std::unique_ptr<LoadedModel> init;
  if (!resuming && !o.init_from.empty()) init = std::make_unique<LoadedModel>(load_model(o.init_from));
  if (init && init->metadata.config.root_relative_positions != o.config.root_relative_positions)
    throw InvalidArgument(o.init_from + " reads motion " +
                          (init->metadata.config.root_relative_positions ? "root-relative" : "in the global layout") +
                          ", and a run seeded by it keeps its normalisation: set root_relative_positions to " +
                          (init->metadata.config.root_relative_positions ? "true" : "false") + " (--config)");
  const NormalizationStats* known_stats = resuming ? &state.metadata.stats : init ? &init->metadata.stats : nullptr;
  Corpus corpus = load_corpus(o, known_stats);
  for (const auto& [reads, flag] : {std::pair{vae_reads_groups(o), "--vae-group-share"},
                                    std::pair{pflow_reads_groups(o), "--pflow-group-share"}})
    if (reads && corpus.group_people.empty())
      throw InvalidArgument(std::string(flag) + " needs group scenes (a corpus with groups/split/train.txt, from "
                            "`umf data synth --train-groups`)");
  if (!resuming) {
    state.metadata.config = o.config;
    state.metadata.stats = corpus.stats;
    // A text encoder trained afresh may read a vocabulary of its own.
    const bool fresh_text = stage_listed(o, "pflow") && !o.warm_start;
    state.metadata.vocabulary = init && !fresh_text ? init->metadata.vocabulary : build_vocabulary(corpus, o);
    state.metadata.training = {{"data", o.data},
                               {"clips", corpus.captions.size()},
                               {"sequences", corpus.sequences.size()},
                               {"group_scenes", corpus.group_people.size()},
                               {"seed", o.seed},
                               {"precision", o.precision}};
  }
  // Read from the run's record, so that --resume keeps it without the flag.
  const bool bf16 = state.metadata.training.value("precision", std::string("fp32")) == "bf16";
  const UmfConfig& config = state.metadata.config;
  if (sflow_reads_groups(o) && !corpus.group_people.empty()) {
    // Refused before any stage trains, not at the first group batch.
    std::vector<int64_t> people_per_scene;
    for (const auto& g : corpus.group_people) people_per_scene.push_back(static_cast<int64_t>(g.size()));
    const int64_t most_context = most_group_context(people_per_scene, config.max_agents);
    if (o.sflow_group_min_context > most_context)
      throw InvalidArgument("--sflow-group-min-context " + std::to_string(o.sflow_group_min_context) +
                            ": the largest group scene gives at most " + std::to_string(most_context) +
                            " earlier people");
  }
  torch::manual_seed(o.seed);  // the initial weights come from the seed too
  UmfModel model(config);
  model->train();
  if (resuming) load_checkpoint_weights(checkpoint, model, nullptr);
  else if (init) initialise_from_model(o, *init, state, model);
  // Only now, so that refused options, data or initial models leave no empty folder behind.
  fs::create_directories(o.work_dir);
  FeatureNorm norm = FeatureNorm::from(state.metadata.stats, state.metadata.config.root_relative_positions);

  TrainSummary summary;
  const double earlier_seconds = state.seconds;  // training time of the runs before this one
  auto elapsed = [&]() { return earlier_seconds + std::chrono::duration<double>(Clock::now() - run_start).count(); };
  auto is_done = [&](const std::string& s) {
    return std::find(state.completed.begin(), state.completed.end(), s) != state.completed.end();
  };
  torch::Tensor latents;  // [sequences, p, r], normalised by the latent statistics
  std::vector<torch::Tensor> group_latents;  // per group scene: [people, p, r], normalised likewise
  auto ensure_latents = [&]() {
    if (latents.defined()) return;
    std::vector<torch::Tensor> features;
    for (const auto& s : corpus.sequences) features.push_back(s.features);
    auto raw = encode_all(model, features, o);
    if (state.latents.empty()) state.latents = LatentStats::compute(raw);
    latents = state.latents.normalize(raw);
    // The group scenes are encoded apart, so that the statistics above are those of the other data alone.
    std::vector<torch::Tensor> people;
    if (flows_read_groups(o))
      for (const auto& g : corpus.group_people) people.insert(people.end(), g.begin(), g.end());
    if (people.empty()) {
      corpus.group_people.clear();
      return;
    }
    auto all = state.latents.normalize(encode_all(model, people, o));
    int64_t first = 0;
    for (const auto& g : corpus.group_people) {
      group_latents.push_back(all.narrow(0, first, static_cast<int64_t>(g.size())));
      first += static_cast<int64_t>(g.size());
    }
    // After every VAE stage the flows read the groups' latents only (1.4 GB less for 1,000 scenes).
    corpus.group_people.clear();
  };

  for (const auto& stage : kStageOrder) {
    if (!stage_listed(o, stage) || is_done(stage)) continue;
    const int total = stage == "vae" ? o.vae_steps : stage == "pflow" ? o.pflow_steps : o.sflow_steps;
    const double base_lr = stage == "vae" ? o.vae_lr : o.flow_lr;
    // The geometric warm-up protects a random decoder from collapsing; a
    // warm-started one already reads z, so it gets the full weights at once.
    // Read from the run's record, so that --resume keeps it without the flag.
    const bool warm_started = state.metadata.training.value("warm_start", false);
    const auto vae_warmup = warm_started ? std::pair{-1.0, 0.0} : o.vae_geometric_warmup;
    std::vector<torch::Tensor> params;
    if (stage == "vae") {
      params = model->vae->parameters();
    } else if (stage == "pflow") {
      params = model->text->parameters();
      auto p = model->pflow->parameters();
      params.insert(params.end(), p.begin(), p.end());
    } else {
      // The text encoder is P-Flow's; S-Flow trains its own weights only.
      params = model->sflow->parameters();
      if (config.sflow_share_pflow) {
        // A shared transformer is registered under P-Flow: S-Flow's own
        // parameters are the adapter's; the shared denoiser trains too.
        auto p = model->pflow->denoiser->parameters();
        params.insert(params.end(), p.begin(), p.end());
      }
    }
    for (auto& p : model->text->parameters()) p.set_requires_grad(stage == "pflow");
    torch::optim::AdamW optimizer(params, torch::optim::AdamWOptions(base_lr).weight_decay(o.weight_decay));
    int start_step = 0;
    if (resuming && state.stage == stage) {
      load_checkpoint_weights(checkpoint, model, &optimizer);
      start_step = state.step;
    }
    resuming = false;
    state.stage = stage;
    if (stage != "vae") ensure_latents();

    std::vector<std::string> columns =
        stage == "vae" ? std::vector<std::string>{"total", "reconstruction", "kl", "velocity", "foot_contact", "bone_length", "pose",
                                                   "group_windows"}
        : stage == "pflow" ? std::vector<std::string>{"total", "stage", "group_rows"}
                           : std::vector<std::string>{"total", "transformation", "reconstruction", "context_agents"};
    LossLog log((fs::path(o.work_dir) / ("loss_" + stage + ".csv")).string(), columns, start_step - 1);

    std::vector<int> pair_clips;
    if (stage == "sflow") {
      for (size_t c = 0; c < corpus.clip_sequences.size(); ++c)
        if (corpus.clip_sequences[c].size() >= 2) pair_clips.push_back(static_cast<int>(c));
      if (pair_clips.empty()) throw InvalidArgument("S-Flow needs multi-person data (InterHuman layout); none was given");
    }
    std::vector<int64_t> people_per_scene, group_sizes;  // the latter: of the scenes of 3 or more
    for (const auto& g : group_latents) {
      people_per_scene.push_back(g.size(0));
      if (g.size(0) >= 3) group_sizes.push_back(g.size(0));
    }
    const int64_t most_context = most_group_context(people_per_scene, config.max_agents);

    double last_loss = 0.0;
    for (int step = start_step; step < total; ++step) {
      if (o.stop && o.stop->load()) {
        state.step = step;
        state.seconds = elapsed();
        save_checkpoint(checkpoint, model, &optimizer, state);
        summary.seconds = elapsed();
        return summary;
      }
      const uint64_t seed = step_seed(o.seed, stage, step);
      std::mt19937_64 rng(seed);
      torch::manual_seed(seed);
      auto gen = torch_generator(seed);
      double lr = learning_rate(base_lr, step, total, std::min(o.warmup_steps, total / 10 + 1));
      set_learning_rate(optimizer, lr);
      // Gradients reset to none, not zero: a parameter a batch does not reach
      // (the empty-prompt tokens, another pyramid level's positions) is then
      // skipped by AdamW, in a resumed run exactly as in an uninterrupted one.
      for (auto& p : params) p.mutable_grad() = torch::Tensor();
      std::vector<double> values;
      torch::Tensor loss;
      // The backward pass runs outside autocast, as autocast requires.
      std::optional<Bf16Autocast> autocast(std::in_place, bf16);
      if (stage == "vae") {
        auto [x, valid, group_windows] =
            vae_batch(corpus, o.vae_batch, o.min_frames, config.max_frames, o.vae_group_share, rng);
        const UmfConfig weights = geometric_warmup(config, step, total, vae_warmup);
        auto l = vae_loss(model->vae->forward(x, valid, gen), x, valid, norm, weights);
        loss = l.total;
        values = {l.total.item<double>(),        l.reconstruction.item<double>(), l.kl.item<double>(),
                  l.velocity.item<double>(),     l.foot_contact.item<double>(),   l.bone_length.item<double>(),
                  l.pose.item<double>(),         static_cast<double>(group_windows)};
      } else if (stage == "pflow") {
        std::uniform_int_distribution<int64_t> pick(0, static_cast<int64_t>(corpus.sequences.size()) - 1);
        std::uniform_int_distribution<size_t> pick_scene(0, std::max<size_t>(group_latents.size(), 1) - 1);
        // Per row: a sequence of the corpus, or (scene >= 0) a group scene's first person.
        std::vector<int64_t> idx(o.flow_batch), scene(o.flow_batch, -1), tokens(o.flow_batch);
        int group_rows = 0;
        for (int b = 0; b < o.flow_batch; ++b) {
          // No extra draw without a share: such runs stay what they were.
          if (pflow_reads_groups(o) && std::bernoulli_distribution(o.pflow_group_share)(rng)) {
            scene[b] = static_cast<int64_t>(pick_scene(rng));
            tokens[b] = 1;  // multi-person data, as generation asks of a group's first person
            ++group_rows;
          } else {
            idx[b] = pick(rng);
            tokens[b] = corpus.sequences[idx[b]].dataset;
          }
        }
        // Captions are drawn after every row, in the order runs without a share have always drawn them.
        std::vector<torch::Tensor> rows;
        std::vector<std::vector<int64_t>> caption_rows;
        for (int b = 0; b < o.flow_batch; ++b) {
          const bool group = scene[b] >= 0;
          rows.push_back(group ? group_latents[scene[b]][0] : latents[idx[b]]);
          const auto& caps = group ? corpus.group_captions[scene[b]] : corpus.captions[corpus.sequences[idx[b]].clip];
          caption_rows.push_back(one_caption_ids(caps, state.metadata.vocabulary, config.text_max_len, rng));
        }
        auto l = model->pflow->training_loss(model->text, batch_token_ids(caption_rows), torch::stack(rows),
                                             torch::tensor(tokens), -1, gen);
        loss = l.loss;
        values = {l.loss.item<double>(), static_cast<double>(l.stage), static_cast<double>(group_rows)};
      } else if (!group_latents.empty() && most_context >= 1 &&
                 std::bernoulli_distribution(o.sflow_group_share)(rng)) {
        // Generation gives S-Flow the people of a group one by one, in the
        // order its prompt introduces them ("two people shake hands, then a
        // third walks up"): a group batch trains that, one context size per
        // batch, each scene's first A people as context and the next as target.
        // No extra draw without a uniform share: such runs stay what they were.
        const bool uniform = o.sflow_uniform_context > 0.0 && std::bernoulli_distribution(o.sflow_uniform_context)(rng);
        const int64_t A = draw_group_context_size(group_sizes, o.sflow_group_min_context, most_context, uniform, rng);
        std::vector<int> eligible;
        for (size_t g = 0; g < group_latents.size(); ++g)
          if (group_latents[g].size(0) > A) eligible.push_back(static_cast<int>(g));
        std::uniform_int_distribution<size_t> pick(0, eligible.size() - 1);
        std::vector<torch::Tensor> prev_rows, target_rows;
        std::vector<int> scenes(o.flow_batch);
        for (int b = 0; b < o.flow_batch; ++b) {
          scenes[b] = eligible[pick(rng)];
          const torch::Tensor& people = group_latents[scenes[b]];
          prev_rows.push_back(people.narrow(0, 0, A));
          target_rows.push_back(people[A]);
        }
        auto ids = caption_ids(corpus.group_captions, state.metadata.vocabulary, scenes, config.text_max_len, rng);
        auto dataset = torch::ones({o.flow_batch}, torch::kLong);
        auto l = model->sflow->training_loss(model->text, ids, torch::stack(prev_rows), torch::stack(target_rows),
                                             dataset, gen, /*group_scene=*/true);
        loss = l.total;
        values = {l.total.item<double>(), l.transformation.item<double>(), l.reconstruction.item<double>(),
                  static_cast<double>(A)};
      } else {
        std::uniform_int_distribution<size_t> pick(0, pair_clips.size() - 1);
        std::vector<int64_t> prev_idx(o.flow_batch), target_idx(o.flow_batch);
        std::vector<int> clips(o.flow_batch);
        for (int b = 0; b < o.flow_batch; ++b) {
          int c = pair_clips[pick(rng)];
          const auto& seqs = corpus.clip_sequences[c];
          // Either person may act first: both orders are trained.
          size_t a = std::uniform_int_distribution<size_t>(0, seqs.size() - 1)(rng);
          size_t r = std::uniform_int_distribution<size_t>(0, seqs.size() - 2)(rng);
          if (r >= a) ++r;
          prev_idx[b] = seqs[a];
          target_idx[b] = seqs[r];
          clips[b] = c;
        }
        auto prev = latents.index_select(0, torch::tensor(prev_idx)).unsqueeze(1);
        auto target = latents.index_select(0, torch::tensor(target_idx));
        auto ids = caption_ids(corpus.captions, state.metadata.vocabulary, clips, config.text_max_len, rng);
        auto dataset = torch::ones({o.flow_batch}, torch::kLong);
        auto l = model->sflow->training_loss(model->text, ids, prev, target, dataset, gen);
        loss = l.total;
        values = {l.total.item<double>(), l.transformation.item<double>(), l.reconstruction.item<double>(), 1.0};
      }
      autocast.reset();
      if (!std::isfinite(values[0]))
        throw Error("training diverged at " + stage + " step " + std::to_string(step) + " (loss is not finite)");
      loss.backward();
      torch::nn::utils::clip_grad_norm_(params, 1.0);
      optimizer.step();
      last_loss = values[0];
      log.write(step, values, lr, elapsed());
      if (o.progress) {
        TrainProgress p;
        p.stage = stage;
        p.step = step + 1;
        p.total = total;
        p.loss = values[0];
        for (size_t i = 1; i < values.size() && i < columns.size(); ++i) p.terms.emplace_back(columns[i], values[i]);
        p.learning_rate = lr;
        p.elapsed_seconds = elapsed();
        o.progress(p);
      }
      if ((step + 1) % o.checkpoint_every == 0 && step + 1 < total) {
        state.step = step + 1;
        state.seconds = elapsed();
        save_checkpoint(checkpoint, model, &optimizer, state);
      }
    }
    state.completed.push_back(stage);
    state.stage.clear();
    state.step = 0;
    state.metadata.training[stage] = {{"steps", total}, {"final_loss", last_loss},
                                      {"batch", stage == "vae" ? o.vae_batch : o.flow_batch}, {"lr", base_lr}};
    if (stage == "vae") state.metadata.training[stage]["group_share"] = o.vae_group_share;
    if (stage == "pflow") state.metadata.training[stage]["group_share"] = o.pflow_group_share;
    if (stage == "sflow") {
      state.metadata.training[stage]["group_share"] = o.sflow_group_share;
      state.metadata.training[stage]["uniform_context"] = o.sflow_uniform_context;
      state.metadata.training[stage]["group_min_context"] = o.sflow_group_min_context;
    }
    summary.steps_done.emplace_back(stage, total);
    summary.final_losses.emplace_back(stage, last_loss);
    state.seconds = elapsed();
    save_checkpoint(checkpoint, model, nullptr, state);
    if (stage == "vae") {  // re-encode with the finished VAE
      latents = torch::Tensor();
      group_latents.clear();
    }
  }

  for (auto& p : model->text->parameters()) p.set_requires_grad(true);
  state.metadata.trained = std::all_of(kStageOrder.begin(), kStageOrder.end(), is_done);
  state.metadata.training["latents"] = state.latents.to_json();
  state.metadata.training["seconds"] = elapsed();
  state.metadata.training["completed"] = state.completed;
  model->eval();
  save_model(o.out, model, state.metadata);
  summary.finished = true;
  summary.seconds = elapsed();
  return summary;
}

}  // namespace umf
