// The evaluator's networks, motion preprocessing, file format and embedding.
#include "umf/eval/evaluator.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <sstream>

#include "evaluator_net.h"
#include "umf/atomic_file.h"
#include "umf/core/error.h"
#include "umf/core/motion_ops.h"
#include "umf/core/tensor_file.h"
#include "umf/model/module_weights.h"
#include "umf/model/text_encoder.h"
#include "umf/retarget/skeleton.h"

#ifndef UMF_DEFAULT_EVALUATOR
#define UMF_DEFAULT_EVALUATOR "samples/models/umf-evaluator.umfe"
#endif

namespace umf {
namespace {

constexpr const char* kFormat = "umf-evaluator";
// Version 2 is the tensor file (umf/core/tensor_file.h); version 1 was a TorchScript archive.
constexpr int64_t kVersion = 2;

#define UMF_EVALUATOR_CONFIG_FIELDS(X)                                                                  \
  X(fps) X(max_frames) X(frame_patch) X(max_people) X(width) X(motion_layers) X(text_layers) X(heads) \
  X(ff) X(embed_dim) X(text_max_len) X(vocab_size)

TransformerOptions stack_options(const EvaluatorConfig& c) { return {c.width, c.heads, c.ff, 0.1, true}; }

}  // namespace

void to_json(nlohmann::json& j, const EvaluatorConfig& c) {
#define X(f) j[#f] = c.f;
  UMF_EVALUATOR_CONFIG_FIELDS(X)
#undef X
}

void from_json(const nlohmann::json& j, EvaluatorConfig& c) {
#define X(f) j.at(#f).get_to(c.f);
  UMF_EVALUATOR_CONFIG_FIELDS(X)
#undef X
}

torch::Tensor evaluator_motion_tokens(const PeopleMotion& people, const EvaluatorConfig& c) {
  if (people.empty()) throw InvalidArgument("evaluator: a scene without people");
  if (static_cast<int>(people.size()) > c.max_people)
    throw InvalidArgument("evaluator: " + std::to_string(people.size()) + " people in one scene, it embeds 1 to " +
                          std::to_string(c.max_people));
  std::vector<JointMotion> motions;
  int frames = c.max_frames;
  for (const auto& p : people) {
    motions.push_back(p.fps == c.fps ? p : resample(p, c.fps));
    frames = std::min(frames, motions.back().num_frames());
  }
  const int tokens = frames / c.frame_patch;
  if (tokens < 1)
    throw InvalidArgument("evaluator: motion of " + std::to_string(frames) + " frames is shorter than one token (" +
                          std::to_string(c.frame_patch) + " frames at " + std::to_string(c.fps) + " fps)");
  // The frame of the first person's first pose: pelvis above the origin, facing +Z.
  const auto& first = motions[0].frames[0];
  const glm::vec3 origin(first[kPelvis].x, 0.0f, first[kPelvis].z);
  const glm::quat facing = facing_to_z(first);
  const int used = tokens * c.frame_patch;
  auto out = torch::empty({static_cast<int64_t>(motions.size()), tokens, c.frame_patch * kEvaluatorFrameFeatures});
  auto acc = out.accessor<float, 3>();
  for (size_t person = 0; person < motions.size(); ++person) {
    const auto& m = motions[person];
    auto at = [&](int t, int j) { return facing * (m.frames[t][j] - origin); };
    for (int t = 0; t < used; ++t) {
      float* row = &acc[person][t / c.frame_patch][(t % c.frame_patch) * kEvaluatorFrameFeatures];
      const glm::vec3 pelvis = at(t, kPelvis);
      int k = 0;
      for (int d = 0; d < 3; ++d) row[k++] = pelvis[d];
      for (int j = 1; j < kNumJoints; ++j) {
        glm::vec3 v = at(t, j) - pelvis;
        for (int d = 0; d < 3; ++d) row[k++] = v[d];
      }
      // Forward differences; the last frame repeats the one before it.
      const int t0 = t + 1 < m.num_frames() ? t : t - 1;
      for (int j = 0; j < kNumJoints; ++j) {
        glm::vec3 v = t0 >= 0 ? (at(t0 + 1, j) - at(t0, j)) * c.fps : glm::vec3(0.0f);
        for (int d = 0; d < 3; ++d) row[k++] = v[d];
      }
    }
  }
  return out;
}

EvaluatorNetImpl::EvaluatorNetImpl(const EvaluatorConfig& c) : config(c) {
  if (c.vocab_size < 4) throw InvalidArgument("evaluator: the vocabulary is empty");
  const int w = c.width;
  motion_in = register_module("motion_in", torch::nn::Linear(c.frame_patch * kEvaluatorFrameFeatures, w));
  person_embed = register_module("person_embed", torch::nn::Embedding(c.max_people, w));
  time_pos = register_parameter("time_pos", torch::randn({c.max_frames / c.frame_patch, w}) * 0.02);
  cls = register_parameter("cls", torch::randn({1, 1, w}) * 0.02);
  motion_stack = register_module("motion_stack", TransformerStack(stack_options(c), c.motion_layers));
  motion_out = register_module("motion_out", torch::nn::Linear(w, c.embed_dim));
  word_embed = register_module("word_embed", torch::nn::Embedding(c.vocab_size, w));
  text_pos = register_parameter("text_pos", torch::randn({c.text_max_len, w}) * 0.02);
  text_stack = register_module("text_stack", TransformerStack(stack_options(c), c.text_layers));
  text_out = register_module("text_out", torch::nn::Linear(w, c.embed_dim));
  torch::NoGradGuard no_grad;
  person_embed->weight.normal_(0.0, 0.02);
  word_embed->weight.normal_(0.0, 0.02);
}

torch::Tensor EvaluatorNetImpl::embed_motion(const std::vector<torch::Tensor>& scenes) {
  // One sequence per scene: [CLS, person 1's tokens, person 2's tokens, padding].
  const int64_t B = static_cast<int64_t>(scenes.size()), w = config.width;
  int64_t longest = 0;
  for (const auto& s : scenes) longest = std::max(longest, s.size(0) * s.size(1));
  std::vector<torch::Tensor> rows;
  auto valid = torch::zeros({B, longest + 1}, torch::kBool);
  for (int64_t b = 0; b < B; ++b) {
    const auto& s = scenes[static_cast<size_t>(b)];  // [P, L, F]
    const int64_t P = s.size(0), L = s.size(1);
    auto x = motion_in->forward(s) + time_pos.slice(0, 0, L).unsqueeze(0) +
             person_embed->forward(torch::arange(P, torch::kLong)).unsqueeze(1);
    rows.push_back(torch::cat({cls.view({1, w}), x.reshape({P * L, w}), torch::zeros({longest - P * L, w})}));
    valid[b].slice(0, 0, 1 + P * L).fill_(true);
  }
  auto out = motion_stack->forward(torch::stack(rows), valid).select(1, 0);
  return torch::nn::functional::normalize(motion_out->forward(out),
                                          torch::nn::functional::NormalizeFuncOptions().dim(1));
}

torch::Tensor EvaluatorNetImpl::embed_text(const torch::Tensor& ids) {
  const int64_t L = std::min<int64_t>(ids.size(1), config.text_max_len);
  auto x = ids.slice(1, 0, L);
  auto valid = x.ne(Vocabulary::kPad);
  auto h = text_stack->forward(word_embed->forward(x) + text_pos.slice(0, 0, L).unsqueeze(0), valid);
  auto mask = valid.unsqueeze(2).to(h.dtype());
  auto pooled = (h * mask).sum(1) / mask.sum(1).clamp_min(1.0);
  return torch::nn::functional::normalize(text_out->forward(pooled),
                                          torch::nn::functional::NormalizeFuncOptions().dim(1));
}

torch::Tensor evaluator_text_ids(const Vocabulary& vocabulary, const std::vector<std::string>& captions, int max_len) {
  std::vector<std::vector<int64_t>> ids;
  for (const auto& c : captions) ids.push_back(vocabulary.encode(c, max_len).ids);
  return batch_token_ids(ids);
}

static void check_evaluator_config(const EvaluatorConfig& c) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw InvalidArgument(std::string("evaluator configuration: ") + what);
  };
  require(std::isfinite(c.fps) && c.fps > 0.0f && c.fps <= 1000.0f, "fps must lie in (0, 1000]");
  require(c.max_frames >= 1 && c.max_frames <= 100000, "max_frames must lie in [1, 100000]");
  require(c.frame_patch >= 1 && c.frame_patch <= 64, "frame_patch must lie in [1, 64]");
  require(c.max_people >= 1 && c.max_people <= 16, "max_people must lie in [1, 16]");
  require(c.heads >= 1 && c.width >= c.heads && c.width <= 8192 && c.width % c.heads == 0,
          "width must be a multiple of heads, at most 8192");
  require(c.ff >= 1 && c.ff <= 65536 && c.embed_dim >= 1 && c.embed_dim <= 8192, "ff or embed_dim out of range");
  require(c.motion_layers >= 1 && c.motion_layers <= 256 && c.text_layers >= 1 && c.text_layers <= 256,
          "layers must lie in [1, 256]");
  require(c.text_max_len >= 2 && c.text_max_len <= 4096, "text_max_len must lie in [2, 4096]");
  require(c.vocab_size >= 0 && c.vocab_size <= 4000000, "vocab_size must lie in [0, 4 M]");
}

void save_evaluator(const std::string& path, EvaluatorNet& net, const Vocabulary& vocabulary,
                    const nlohmann::json& training) {
  nlohmann::json meta = {{"config", net->config}, {"vocabulary", vocabulary.to_json()}, {"training", training}};
  ModuleTensors tensors = module_tensors(*net, TensorDtype::kFloat32);
  write_tensor_file(path, kFormat, kVersion, meta, tensors.entries);
}

LoadedEvaluator load_evaluator(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw DataError(path, "evaluator file does not exist");
  if (!TensorFile::has_magic(path))
    throw DataError(path, "not a current UMF evaluator file (an old version-1 file is a TorchScript archive, which can "
                          "run code when it is loaded; if you trust it, convert it once with "
                          "`umf model convert --trusted --in OLD.umfe --out NEW.umfe`)");
  const TensorFile file = TensorFile::open(path, kFormat);
  if (file.version() != kVersion) throw DataError(path, "unsupported evaluator file version");
  LoadedEvaluator out;
  EvaluatorConfig config;
  try {
    const auto& meta = file.metadata();
    config = meta.at("config").get<EvaluatorConfig>();
    check_evaluator_config(config);
    out.vocabulary = Vocabulary::from_json(meta.at("vocabulary"));
    out.training = meta.value("training", nlohmann::json::object());
  } catch (const std::exception& e) {
    throw DataError(path, std::string("malformed evaluator metadata: ") + e.what());
  }
  int64_t stored = 0;
  for (const auto& [name, record] : file.tensors()) stored += record.numel();
  const int64_t words = int64_t{config.vocab_size} * config.width;
  if (stored < words) throw DataError(path, "the file holds fewer weights than its vocabulary's embedding needs");
  out.net = EvaluatorNet(config);
  load_module_tensors(*out.net, file);
  out.net->eval();
  return out;
}

// The version-1 reader: a TorchScript archive, whose code runs as it is read.
LoadedEvaluator load_legacy_evaluator(const std::string& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error&) {
    throw DataError(path, "not a readable evaluator file (missing, truncated or foreign)");
  }
  c10::IValue format, meta_value;
  if (!archive.try_read("umf_evaluator_format", format) || !format.isString() || format.toStringRef() != kFormat)
    throw DataError(path, "not a UMF evaluator file");
  if (!archive.try_read("umf_evaluator_metadata", meta_value) || !meta_value.isString())
    throw DataError(path, "evaluator file has no metadata");
  LoadedEvaluator out;
  EvaluatorConfig config;
  try {
    auto meta = nlohmann::json::parse(meta_value.toStringRef());
    config = meta.at("config").get<EvaluatorConfig>();
    out.vocabulary = Vocabulary::from_json(meta.at("vocabulary"));
    out.training = meta.value("training", nlohmann::json::object());
  } catch (const std::exception& e) {
    throw DataError(path, std::string("malformed evaluator metadata: ") + e.what());
  }
  out.net = EvaluatorNet(config);
  try {
    out.net->load(archive);
  } catch (const c10::Error& e) {
    throw DataError(path, "evaluator weights do not match its configuration");
  }
  out.net->eval();
  return out;
}

void convert_legacy_evaluator(const std::string& in, const std::string& out) {
  LoadedEvaluator e = load_legacy_evaluator(in);
  save_evaluator(out, e.net, e.vocabulary, e.training);
}

namespace {

class TrainedEvaluator : public MotionEvaluator {
 public:
  explicit TrainedEvaluator(LoadedEvaluator loaded) : e_(std::move(loaded)) {}

  Embeddings embed_motions(const std::vector<PeopleMotion>& scenes) const override {
    torch::InferenceMode inference;
    const auto& c = e_.net->config;
    Embeddings out;
    out.dim = c.embed_dim;
    constexpr size_t kChunk = 64;
    for (size_t first = 0; first < scenes.size(); first += kChunk) {
      std::vector<torch::Tensor> tokens, swapped;
      std::vector<int64_t> pairs;  // rows of this chunk with two people
      for (size_t s = first; s < std::min(scenes.size(), first + kChunk); ++s) {
        tokens.push_back(evaluator_motion_tokens(scenes[s], c));
        if (scenes[s].size() == 2) {
          swapped.push_back(evaluator_motion_tokens({scenes[s][1], scenes[s][0]}, c));
          pairs.push_back(static_cast<int64_t>(s - first));
        }
      }
      auto e = e_.net->embed_motion(tokens);
      if (!pairs.empty()) {
        auto index = torch::tensor(pairs);
        auto both = e.index_select(0, index) + e_.net->embed_motion(swapped);
        e.index_copy_(0, index, torch::nn::functional::normalize(both, torch::nn::functional::NormalizeFuncOptions().dim(1)));
      }
      append(out, e);
    }
    return out;
  }

  Embeddings embed_texts(const std::vector<std::string>& captions) const override {
    torch::InferenceMode inference;
    const auto& c = e_.net->config;
    Embeddings out;
    out.dim = c.embed_dim;
    constexpr size_t kChunk = 256;
    for (size_t first = 0; first < captions.size(); first += kChunk) {
      std::vector<std::string> part(captions.begin() + static_cast<long>(first),
                                    captions.begin() + static_cast<long>(std::min(captions.size(), first + kChunk)));
      append(out, e_.net->embed_text(evaluator_text_ids(e_.vocabulary, part, c.text_max_len)));
    }
    return out;
  }

  EvaluatorConfig config() const override { return e_.net->config; }

 private:
  static void append(Embeddings& out, const torch::Tensor& rows) {
    auto r = rows.contiguous();
    out.data.insert(out.data.end(), r.data_ptr<float>(), r.data_ptr<float>() + r.numel());
    out.rows += static_cast<int>(r.size(0));
  }

  mutable LoadedEvaluator e_;  // modules run forward without changing; torch has no const forward
};

}  // namespace

std::string default_evaluator_path() {
  const char* env = std::getenv("UMF_EVALUATOR");
  return env && *env ? env : UMF_DEFAULT_EVALUATOR;
}

std::unique_ptr<MotionEvaluator> MotionEvaluator::load(const std::string& path) {
  return std::make_unique<TrainedEvaluator>(load_evaluator(path));
}

}  // namespace umf
