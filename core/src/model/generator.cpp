// The Generator facade: Algorithm 1 of the paper on a loaded model file.
#include "umf/generator.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "umf/core/features.h"
#include "umf/core/wordnet.h"
#include "umf/model/bf16_autocast.h"
#include "umf/model/latent_stats.h"
#include "umf/model/model_file.h"
#include "umf/model/packed_linear.h"
#include "umf/retarget/agent_separation.h"
#include "umf/retarget/foot_lock.h"
#include "umf/retarget/kinematics.h"
#include "umf/retarget/striped_threads.h"

#ifndef UMF_DEFAULT_MODEL
#define UMF_DEFAULT_MODEL "samples/models/umf-default.umf"
#endif

namespace umf {

// Standard deviation, in frames, of the solve's zero-phase smoothing of generated motion.
constexpr float kGeneratedMotionSmoothing = 1.0f;

namespace {

class ModelGenerator : public Generator {
 public:
  ModelGenerator(LoadedModel loaded, std::string path) : m_(std::move(loaded)), path_(std::move(path)) {
    const auto& training = m_.metadata.training;
    if (!training.contains("latents")) throw DataError(path_, "model file has no latent statistics (it was never trained)");
    try {
      latents_ = LatentStats::from_json(training.at("latents"));
    } catch (const nlohmann::json::exception& e) {
      throw DataError(path_, std::string("malformed latent statistics: ") + e.what());
    }
    if (static_cast<int>(latents_.mean.size()) != m_.metadata.config.latent_dim)
      throw DataError(path_, "latent statistics do not match the latent size");
    m_.model->eval();
    packed_ = PackedWeights::pack(*m_.model);
  }

  ModelInfo info() const override {
    const auto& c = m_.metadata.config;
    ModelInfo i;
    i.name = path_;
    i.fps = c.fps;
    i.min_seconds = 1.0f;
    i.max_seconds = static_cast<float>(c.max_frames) / c.fps;
    i.max_agents = c.max_agents;
    int64_t n = 0;
    for (const auto& p : m_.model->parameters()) n += p.numel();
    i.parameters = n;
    i.description = m_.metadata.trained ? "trained UMF model" : "UMF model with untrained stages";
    return i;
  }

  std::vector<std::string> unknown_words(const std::string& prompt) const override {
    return m_.metadata.vocabulary.encode(normalized_prompt(prompt), m_.metadata.config.text_max_len).unknown_words;
  }

  Scene generate(const GenerateParams& p) override { return std::move(generate_batch({p}).front()); }

  std::vector<Scene> generate_batch(const std::vector<GenerateParams>& batch) override {
    if (batch.empty()) return {};
    const ModelInfo mi = info();
    const GenerateParams& p = batch.front();  // budgets, agents, seed, callbacks
    for (const auto& q : batch) {
      validate(q, mi);
      if (q.agents != p.agents || q.pflow_low_steps != p.pflow_low_steps || q.pflow_high_steps != p.pflow_high_steps ||
          q.sflow_steps != p.sflow_steps || q.guidance != p.guidance || q.sflow_guidance != p.sflow_guidance ||
          q.sflow_guided_until != p.sflow_guided_until || q.use_rk4 != p.use_rk4 || q.bf16 != p.bf16 ||
          q.packed_weights != p.packed_weights)
        throw InvalidArgument(
            "a generation batch needs one agent count, step budget, guidance and precision for all its scenes");
    }
    const auto& c = m_.metadata.config;
    // Only when it changes: libtorch's set_num_threads rebuilds its thread
    // pool every time, which cost every call from Python (threads=0 passes
    // the core count) about 50 ms.
    if (p.threads > 0 && p.threads != torch::get_num_threads()) torch::set_num_threads(p.threads);
    torch::InferenceMode inference;
    Bf16Autocast autocast(p.bf16);
    PackedWeightsScope packed(p.packed_weights && !p.bf16 ? packed_.get() : nullptr);
    auto gen = at::make_generator<at::CPUGeneratorImpl>(p.seed);
    const int64_t B = static_cast<int64_t>(batch.size());

    std::vector<std::vector<int64_t>> token_ids;
    std::vector<std::vector<std::string>> unknown;
    for (const auto& q : batch) {
      auto encoded = m_.metadata.vocabulary.encode(normalized_prompt(q.prompt), c.text_max_len);
      token_ids.push_back(encoded.ids);
      unknown.push_back(encoded.unknown_words);
    }
    auto ids = batch_token_ids(token_ids);

    // Progress counts field evaluations: P-Flow, then N - 1 S-Flow passes, then the decode.
    const int rk = p.use_rk4 ? 4 : 1;
    const double pflow_evals = rk * (p.pflow_low_steps + p.pflow_high_steps);
    const double sflow_evals = rk * p.sflow_steps * (p.agents - 1);
    const double total = pflow_evals + sflow_evals + 1.0;
    double done = 0.0;
    std::string stage = "P-Flow";
    auto tick = [&]() {
      if (p.cancel && p.cancel->load()) throw Cancelled();
      done += 1.0;
      if (p.progress) p.progress(static_cast<float>(done / total), stage);
    };

    auto cond = m_.model->text->forward(ids);
    const bool guided = p.guidance != 1.0f || (p.agents > 1 && p.sflow_guidance != 1.0f);
    TextCondition cond_pair = guided ? cat_conditions(cond, m_.model->text->empty(B)) : cond;
    // A single person was learnt from single-person data, a group's first person from multi-person data.
    auto dataset = torch::full({B}, p.agents == 1 ? 0 : 1, torch::kLong);

    FlowSampleOptions po;
    po.guidance = p.guidance;
    po.method = p.use_rk4 ? Integrator::kRk4 : Integrator::kEuler;
    po.generator = gen;
    po.after_evaluation = tick;
    const int K = c.pyramid_stages;
    if (K == 1) po.steps = {p.pflow_low_steps + p.pflow_high_steps};
    else {
      po.steps.assign(K, 0);
      po.steps[K - 1] = p.pflow_high_steps;
      // Low-resolution steps are shared out over the coarser stages.
      for (int k = 0; k < K - 1; ++k) po.steps[k] = p.pflow_low_steps / (K - 1) + (k < p.pflow_low_steps % (K - 1));
    }
    std::vector<torch::Tensor> generated = {m_.model->pflow->sample(cond_pair, dataset, po)};  // [B, p, r]

    stage = "S-Flow";
    FlowSampleOptions so = po;
    so.steps = {p.sflow_steps};
    so.guidance = p.sflow_guidance;
    so.guided_until = p.sflow_guided_until;
    for (int i = 1; i < p.agents; ++i) {
      auto prev = torch::stack(generated, 1);  // [B, i, p, r]
      generated.push_back(m_.model->sflow->sample(prev, cond_pair, dataset, so, p.agents >= 3));
    }

    stage = "decode";
    tick();
    auto z = latents_.denormalize(torch::stack(generated, 1));  // [B, N, p, r]
    const FeatureNorm norm = FeatureNorm::from(m_.metadata.stats, m_.metadata.config.root_relative_positions);
    std::vector<Scene> scenes(batch.size());
    // Scenes of one length decode together.
    std::vector<bool> decoded_scene(batch.size(), false);
    for (size_t first = 0; first < batch.size(); ++first) {
      if (decoded_scene[first]) continue;
      const int frames = frames_of(batch[first]);
      std::vector<int64_t> same;
      for (size_t b = first; b < batch.size(); ++b)
        if (!decoded_scene[b] && frames_of(batch[b]) == frames) same.push_back(static_cast<int64_t>(b));
      auto zs = z.index_select(0, torch::tensor(same)).reshape({-1, z.size(2), z.size(3)});  // [S N, p, r]
      auto features = norm.denormalize_in_place(m_.model->vae->decode(zs, frames)).contiguous();  // [S N, T, 262]
      for (size_t s = 0; s < same.size(); ++s) {
        const auto b = static_cast<size_t>(same[s]);
        scenes[b] = make_scene(batch[b], features.narrow(0, static_cast<int64_t>(s) * p.agents, p.agents), unknown[b]);
        decoded_scene[b] = true;
      }
    }
    if (p.progress) p.progress(1.0f, "done");
    return scenes;
  }

 private:
  int frames_of(const GenerateParams& q) const {
    return static_cast<int>(std::lround(q.seconds * m_.metadata.config.fps));
  }

  // features: [N, T, 262] denormalised, one row per agent.
  Scene make_scene(const GenerateParams& q, const torch::Tensor& features, std::vector<std::string> unknown) const {
    const auto& c = m_.metadata.config;
    Scene scene;
    scene.fps = c.fps;
    scene.prompt = q.prompt;
    scene.seed = q.seed;
    scene.model = path_;
    scene.unknown_words = std::move(unknown);
    const int64_t N = features.size(0);
    std::vector<FloatArray> rows(static_cast<size_t>(N));
    for (int64_t a = 0; a < N; ++a) {
      rows[a].shape = {features.size(1), c.feature_dim};
      auto t = features[a].contiguous();
      rows[a].data.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
    }
    // Each agent is converted and solved on its own: on every thread
    // libtorch has (the solve is 1.7 ms per agent of 10 s).
    scene.agents.resize(static_cast<size_t>(N));
    auto convert = [&](int64_t a) {
      const FloatArray& f = rows[a];
      AgentMotion& agent = scene.agents[a];
      agent.name = "agent_" + std::to_string(a + 1);
      agent.joints = positions_from_features(f, c.fps);
      agent.rotations = rotations_from_features(f);
      for (int64_t r = 0; r < f.rows(); ++r) {
        const float* row = f.row(r) + kContactsOffset;
        agent.contacts.push_back({row[0] > 0.5f ? 1.0f : 0.0f, row[1] > 0.5f ? 1.0f : 0.0f,
                                  row[2] > 0.5f ? 1.0f : 0.0f, row[3] > 0.5f ? 1.0f : 0.0f});
      }
      if (q.solve_skeleton) solve_onto_skeleton(agent);
    };
    run_striped(static_cast<int>(N), torch::get_num_threads(), 1, [&](int a, int) { convert(a); });
    if (q.keep_apart) {
      SeparationOptions separation;
      separation.measure_overlap_before = false;  // the report is not kept
      separate_agents(scene, separation);
    }
    return scene;
  }

  // The exporters' solve (retarget/src/export.cpp), done once here so that the
  // joints every consumer sees are the ones a BVH or FBX file will hold. The
  // decoder's joints jitter from frame to frame, so the smoothing is stronger
  // than the exporters' 0.5 frames: with the default model, 1 frame halves the
  // jerk and raises R-top3 (docs/RESULTS.md).
  static void solve_onto_skeleton(AgentMotion& agent) {
    SolveOptions solve;
    solve.hints = agent.rotations;
    solve.smoothing = kGeneratedMotionSmoothing;
    solve.reach_limb_ends = true;
    RotationMotion motion = solve_rotations(agent.joints, estimate_skeleton(agent.joints), solve);
    lift_above_floor(motion);
    lock_feet(motion, agent.contacts);
    agent.joints = forward_kinematics(motion);
    agent.rotations = motion.rotations;
  }

  // Words the vocabulary lacks are replaced by a known base form when one
  // exists ("waving" -> "wave"); the rest stay and are reported as unknown.
  std::string normalized_prompt(const std::string& prompt) const {
    const auto& vocab = m_.metadata.vocabulary;
    std::string out;
    for (const auto& w : Vocabulary::split(prompt)) {
      std::string word = w;
      if (!vocab.contains(word) && std::isalpha(static_cast<unsigned char>(word[0])))
        for (const auto& base : candidate_base_forms(word))
          if (vocab.contains(base)) {
            word = base;
            break;
          }
      if (!out.empty()) out += ' ';
      out += word;
    }
    return out;
  }

  static constexpr int kMaxSteps = 10000;
  static constexpr float kMaxGuidance = 100.0f;

  static void validate(const GenerateParams& p, const ModelInfo& mi) {
    bool blank = true;
    for (char ch : p.prompt) blank = blank && std::isspace(static_cast<unsigned char>(ch));
    if (blank) throw InvalidArgument("the prompt is empty");
    if (p.agents < 1 || p.agents > mi.max_agents)
      throw InvalidArgument("agents must be between 1 and " + std::to_string(mi.max_agents) + ", got " +
                            std::to_string(p.agents));
    if (!(p.seconds >= mi.min_seconds && p.seconds <= mi.max_seconds))
      throw InvalidArgument("seconds must be between " + plain_number(mi.min_seconds) + " and " +
                            plain_number(mi.max_seconds) + " for this model, got " + plain_number(p.seconds));
    // Step counts past kMaxSteps only take longer (Euler steps of 1/10000 of the path are already exact to
    // rounding); guidance past kMaxGuidance only overshoots.
    if (p.pflow_low_steps < 0 || p.pflow_high_steps < 1 || p.pflow_low_steps > kMaxSteps ||
        p.pflow_high_steps > kMaxSteps)
      throw InvalidArgument("P-Flow steps must be LOW in 0-10000 and HIGH in 1-10000 (LOW 0: full resolution only), got " +
                            std::to_string(p.pflow_low_steps) + "," + std::to_string(p.pflow_high_steps));
    if (p.sflow_steps < 1 || p.sflow_steps > kMaxSteps)
      throw InvalidArgument("S-Flow steps must lie in 1-10000, got " + std::to_string(p.sflow_steps));
    if (!(p.guidance >= 0.0f && p.guidance <= kMaxGuidance))
      throw InvalidArgument("guidance must lie in 0-100, got " + plain_number(p.guidance));
    if (!(p.sflow_guidance >= 0.0f && p.sflow_guidance <= kMaxGuidance))
      throw InvalidArgument("S-Flow guidance must lie in 0-100, got " + plain_number(p.sflow_guidance));
    if (!(p.sflow_guided_until > 0.0f && p.sflow_guided_until <= 1.0f))
      throw InvalidArgument("S-Flow's guided part of the path must be in (0, 1], got " +
                            plain_number(p.sflow_guided_until));
  }

  // 6, 0.5, 1e+09, nan: as a user would type it, not std::to_string's 6.000000.
  static std::string plain_number(double value) {
    std::ostringstream text;
    text << value;
    return text.str();
  }

  LoadedModel m_;
  std::string path_;
  LatentStats latents_;
  std::shared_ptr<PackedWeights> packed_;  // the model's Linear weights, packed once for generation
};

}  // namespace

GenerateParams default_generate_params() { return GenerateParams{}; }

std::string default_model_path() {
  const char* env = std::getenv("UMF_MODEL");
  return env && *env ? env : UMF_DEFAULT_MODEL;
}

std::unique_ptr<Generator> Generator::load(const std::string& model_path) {
  return std::make_unique<ModelGenerator>(load_model(model_path), model_path);
}

}  // namespace umf
