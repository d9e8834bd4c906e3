// The evaluation protocol: real clips of a split, generated scenes for their
// captions, evaluator embeddings, the metrics per replication, the tables.
#include "umf/eval/evaluation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/physics_check.h"
#include "umf/core/seed_mix.h"
#include "umf/eval/pair_spacing.h"

namespace umf {
namespace fs = std::filesystem;
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct RealClip {
  std::string id;
  PeopleMotion people;
  std::vector<std::string> captions;
  float seconds = 0.0f;
};

uint64_t mix(uint64_t a, uint64_t b) { return mix_seed(a, b); }

// The clips of one data set and split at `fps`, a seeded random subset of
// `max_clips` when that is not -1. Mirrored copies are left out.
std::vector<RealClip> load_real(const std::string& folder, const std::string& split, float fps, float max_seconds,
                                int max_clips, uint64_t seed) {
  LoadOptions load;
  load.split = split;
  load.fps = fps;
  load.include_mirrored = false;
  load.min_seconds = 1.0f;
  load.max_seconds = max_seconds;
  std::vector<RealClip> out;
  for (const auto& clip : load_dataset(folder, load)) {
    if (clip.captions.empty() || clip.people.empty()) continue;
    RealClip r;
    r.id = clip.id;
    for (const auto& f : clip.people) r.people.push_back(positions_from_features(f, clip.fps));
    for (const auto& c : clip.captions) r.captions.push_back(c.text);
    r.seconds = static_cast<float>(clip.num_frames()) / clip.fps;
    out.push_back(std::move(r));
  }
  std::mt19937_64 rng(seed);
  std::shuffle(out.begin(), out.end(), rng);
  if (max_clips >= 0 && static_cast<int>(out.size()) > max_clips) out.resize(static_cast<size_t>(max_clips));
  return out;
}

// One caption per clip, drawn afresh for every replication.
std::vector<std::string> pick_captions(const std::vector<RealClip>& clips, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::string> out;
  for (const auto& c : clips) out.push_back(c.captions[std::uniform_int_distribution<size_t>(0, c.captions.size() - 1)(rng)]);
  return out;
}

class SceneMaker {
 public:
  SceneMaker(Generator& generator, const EvalOptions& o) : g_(generator), o_(o), info_(generator.info()) {}

  // One scene of `agents` people per prompt, `batch` scenes per network pass.
  std::vector<PeopleMotion> make(const std::vector<std::string>& prompts, const std::vector<float>& seconds, int agents,
                                 uint64_t seed, const std::string& stage) const {
    std::vector<PeopleMotion> out;
    const size_t batch = static_cast<size_t>(std::max(1, o_.generation_batch));
    for (size_t first = 0; first < prompts.size(); first += batch) {
      std::vector<GenerateParams> params;
      for (size_t i = first; i < std::min(prompts.size(), first + batch); ++i) {
        GenerateParams p = default_generate_params();
        p.prompt = prompts[i];
        p.agents = agents;
        p.seconds = std::clamp(seconds[i], info_.min_seconds, info_.max_seconds);
        p.seed = mix(seed, first);
        p.pflow_low_steps = o_.pflow_low_steps;
        p.pflow_high_steps = o_.pflow_high_steps;
        p.sflow_steps = o_.sflow_steps;
        p.guidance = o_.guidance;
        p.sflow_guidance = o_.sflow_guidance;
        p.sflow_guided_until = o_.sflow_guided_until;
        p.keep_apart = o_.keep_apart;
        p.solve_skeleton = o_.solve_skeleton;
        p.bf16 = o_.bf16;
        params.push_back(std::move(p));
      }
      for (auto& scene : g_.generate_batch(params)) {
        PeopleMotion people;
        for (auto& a : scene.agents) people.push_back(std::move(a.joints));
        out.push_back(std::move(people));
      }
      if (o_.progress) o_.progress(stage, static_cast<int>(out.size()), static_cast<int>(prompts.size()));
    }
    return out;
  }

  float fps() const { return info_.fps; }

 private:
  Generator& g_;
  const EvalOptions& o_;
  ModelInfo info_;
};

MotionClip as_clip(const PeopleMotion& people) {
  MotionClip clip;
  clip.fps = people.at(0).fps;
  for (const auto& p : people) clip.people.push_back(features_from_positions(p));
  return clip;
}

// The physical figures of a set of scenes: foot sliding (cm per contact
// frame), ground penetration (cm), overlap between people (cm), bone drift
// (cm), jerk (m/s^3).
std::vector<double> physics_figures(const std::vector<PeopleMotion>& scenes, int threads) {
  std::vector<MotionClip> clips;
  for (const auto& s : scenes) clips.push_back(as_clip(s));
  PhysicsReport r = summarize_physics(clips, threads);
  const bool several = !scenes.empty() && scenes[0].size() > 1;
  return {100.0 * r.foot_slide_m_per_frame, 100.0 * r.ground_penetration_mean_m,
          several ? 100.0 * r.interpenetration_mean_m : kNaN, 100.0 * r.bone_drift_mean_m, r.jerk_mean};
}

const std::vector<std::string> kTextColumns = {"R-top1", "R-top2", "R-top3", "FID", "MM Dist", "Diversity", "MultiModality"};
const std::vector<std::string> kPhysicsColumns = {"foot sliding (cm/frame)", "ground penetration (cm)",
                                                  "overlap between people (cm)", "bone drift (cm)", "jerk (m/s^3)"};

std::vector<PeopleMotion> people_of(const std::vector<RealClip>& clips) {
  std::vector<PeopleMotion> out;
  for (const auto& c : clips) out.push_back(c.people);
  return out;
}

std::vector<float> seconds_of(const std::vector<RealClip>& clips) {
  std::vector<float> out;
  for (const auto& c : clips) out.push_back(c.seconds);
  return out;
}

// Random halves of the rows 0..n-1. FID has a bias that grows as the sets
// shrink, so the ground-truth floor (half against half) and the model's FID
// (generated rows of one half against real rows of the other) use sets of
// the same sizes.
std::pair<std::vector<int>, std::vector<int>> halves(int n, uint64_t seed) {
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  const auto mid = order.begin() + n / 2;
  return {std::vector<int>(order.begin(), mid), std::vector<int>(mid, order.end())};
}

const std::vector<std::string> kSpacingColumns = {"closest pelvises (m)", "closest pelvises, touching (m)",
                                                  "hands meet, touching", "hands meet, not touching"};

std::vector<PairCloseness> closeness_of(const std::vector<PeopleMotion>& scenes) {
  std::vector<PairCloseness> out;
  for (const auto& s : scenes) out.push_back(pair_closeness(s.at(0), s.at(1)));
  return out;
}

std::vector<double> spacing_figures(const std::vector<PairCloseness>& scenes, const std::vector<bool>& touching) {
  const PairSpacing s = pair_spacing(scenes, touching);
  return {s.median_closest_pelvises_m, s.median_closest_pelvises_touching_m, s.hands_meet_touching, s.hands_meet_other};
}

struct SetResult {
  MetricTable text;
  std::vector<double> real_physics;
  std::vector<std::vector<double>> generated_physics;  // per replication
  std::vector<double> real_spacing;                    // pairs only (kSpacingColumns)
  int touching_clips = 0;                              // real pairs whose hands meet
  std::vector<std::vector<double>> generated_spacing;  // per replication
};

// Table 1 rows for one set (single people or pairs).
SetResult evaluate_set(const EvalOptions& o, const std::string& name, const std::string& title,
                       const std::vector<RealClip>& clips, int agents, int batch, const SceneMaker& maker,
                       const MotionEvaluator& evaluator) {
  SetResult out;
  out.text.name = name;
  out.text.title = title + (o.mm_prompts > 0 ? "; MultiModality from " + std::to_string(o.mm_prompts) + " prompts x " +
                                                   std::to_string(o.mm_samples) + " samples, interval over prompts"
                                             : "");
  out.text.columns = kTextColumns;
  if (static_cast<int>(clips.size()) < batch)
    throw InvalidArgument(title + ": " + std::to_string(clips.size()) + " clips do not fill one R-precision batch of " +
                          std::to_string(batch));
  const Embeddings real = evaluator.embed_motions(people_of(clips));
  const auto seconds = seconds_of(clips);
  std::vector<bool> touching;  // per clip, whether the real pair's hands meet
  if (agents == 2) {
    const auto real_closeness = closeness_of(people_of(clips));
    for (const auto& c : real_closeness) touching.push_back(c.closest_wrists_m < kHandsMeetM);
    out.touching_clips = static_cast<int>(std::count(touching.begin(), touching.end(), true));
    out.real_spacing = spacing_figures(real_closeness, touching);
  }
  std::vector<std::vector<double>> gt(kTextColumns.size()), model(kTextColumns.size());
  for (int r = 0; r < o.replications; ++r) {
    const uint64_t seed = mix(o.seed, static_cast<uint64_t>(1000 + r) + (agents << 20));
    const auto captions = pick_captions(clips, seed);
    const Embeddings text = evaluator.embed_texts(captions);
    auto generated_people = maker.make(captions, seconds, agents, seed + 1,
                                       "generate " + name + " " + std::to_string(r + 1) + "/" + std::to_string(o.replications));
    const Embeddings generated = evaluator.embed_motions(generated_people);
    auto rg = r_precision(real, text, batch, seed + 2);
    auto [half_a, half_b] = halves(real.rows, seed + 3);
    const Embeddings real_b = select_rows(real, half_b);
    std::vector<double> gt_row = {rg.top1, rg.top2, rg.top3, frechet_distance(select_rows(real, half_a), real_b), rg.mm_dist,
                                  diversity(real, o.diversity_pairs, seed + 4), kNaN};
    auto rm = r_precision(generated, text, batch, seed + 2);
    std::vector<double> model_row = {rm.top1, rm.top2, rm.top3, frechet_distance(select_rows(generated, half_a), real_b),
                                     rm.mm_dist,
                                     diversity(generated, o.diversity_pairs, seed + 4), kNaN};
    for (size_t c = 0; c < kTextColumns.size(); ++c) {
      gt[c].push_back(gt_row[c]);
      model[c].push_back(model_row[c]);
    }
    out.generated_physics.push_back(physics_figures(generated_people, o.threads > 0 ? o.threads : 2));
    if (agents == 2) out.generated_spacing.push_back(spacing_figures(closeness_of(generated_people), touching));
  }
  // MultiModality: samples of one prompt, once per evaluation; the interval runs over prompts.
  std::vector<double> mm_values;
  if (o.mm_prompts > 0 && o.mm_samples >= 2) {
    const int prompts = std::min<int>(o.mm_prompts, static_cast<int>(clips.size()));
    const auto captions = pick_captions(clips, mix(o.seed, 77));
    for (int p = 0; p < prompts; ++p) {
      std::vector<std::string> same(static_cast<size_t>(o.mm_samples), captions[static_cast<size_t>(p)]);
      std::vector<float> secs(same.size(), clips[static_cast<size_t>(p)].seconds);
      auto samples = maker.make(same, secs, agents, mix(o.seed, 5000 + p), "multimodality " + name);
      mm_values.push_back(multimodality({evaluator.embed_motions(samples)}, o.mm_pairs, mix(o.seed, 9000 + p)));
      if (o.progress) o.progress("multimodality " + name, p + 1, prompts);
    }
  }
  std::vector<Interval> gt_values, model_values;
  for (size_t c = 0; c < kTextColumns.size(); ++c) {
    gt_values.push_back(kTextColumns[c] == "MultiModality" ? Interval{kNaN, 0.0} : interval95(gt[c]));
    model_values.push_back(kTextColumns[c] == "MultiModality"
                               ? (mm_values.empty() ? Interval{kNaN, 0.0} : interval95(mm_values))
                               : interval95(model[c]));
  }
  out.text.rows.push_back({"Ground Truth", gt_values});
  out.text.rows.push_back({o.label, model_values});
  out.real_physics = physics_figures(people_of(clips), o.threads > 0 ? o.threads : 2);
  return out;
}

// Per agent of a scene: overlap with the earlier agents (cm, mean over
// frames), spacing to the nearest other agent (m, mean over frames), foot
// sliding (cm per contact frame) and bone drift (cm).
struct AgentFigures {
  double overlap_cm = 0, spacing_m = 0, foot_slide_cm = 0, bone_drift_cm = 0;
};

std::vector<AgentFigures> agent_figures(const PeopleMotion& people) {
  const size_t n = people.size();
  int frames = people[0].num_frames();
  for (const auto& p : people) frames = std::min(frames, p.num_frames());
  std::vector<AgentFigures> out(n);
  for (size_t k = 0; k < n; ++k) {
    double overlap = 0.0, spacing = 0.0;
    for (int t = 0; t < frames; ++t) {
      double worst = 0.0, nearest = std::numeric_limits<double>::infinity();
      for (size_t j = 0; j < n; ++j) {
        if (j == k) continue;
        if (j < k) worst = std::max(worst, capsule_overlap(people[k].frames[t], people[j].frames[t]));
        glm::vec3 d = people[k].frames[t][0] - people[j].frames[t][0];
        nearest = std::min(nearest, std::sqrt(static_cast<double>(d.x * d.x + d.z * d.z)));
      }
      overlap += worst;
      spacing += n > 1 ? nearest : 0.0;
    }
    out[k].overlap_cm = 100.0 * overlap / frames;
    out[k].spacing_m = spacing / frames;
    ClipPhysics single = measure_clip_physics(as_clip({people[k]}));
    out[k].foot_slide_cm = single.contact_frames > 0 ? 100.0 * single.foot_slide_sum_m / single.contact_frames : 0.0;
    out[k].bone_drift_cm = 100.0 * single.bone_drift_m;
  }
  return out;
}

const std::vector<std::string> kGroupColumns = {
    "scenes",
    "real: distance to nearest real",
    "generated: distance to nearest real",
    "real: spacing (m)",
    "generated: spacing (m)",
    "real: overlap with earlier (cm)",
    "generated: overlap with earlier (cm)",
    "real: foot sliding (cm/frame)",
    "generated: foot sliding (cm/frame)",
    "generated: bone drift (cm)"};

MetricTable evaluate_groups(const EvalOptions& o, const std::vector<RealClip>& groups, const SceneMaker& maker,
                            const MotionEvaluator& evaluator) {
  MetricTable table;
  table.name = "groups";
  table.title = "Group scenes (3 to 10 people, never trained on): figures by agent index";
  table.columns = kGroupColumns;
  // Real agents, one at a time, as the single-person reference.
  std::vector<PeopleMotion> real_agents;
  std::vector<int> real_scene, real_index;
  for (size_t s = 0; s < groups.size(); ++s)
    for (size_t k = 0; k < groups[s].people.size(); ++k) {
      real_agents.push_back({groups[s].people[k]});
      real_scene.push_back(static_cast<int>(s));
      real_index.push_back(static_cast<int>(k));
    }
  const Embeddings real = evaluator.embed_motions(real_agents);
  int most = 0;
  for (const auto& g : groups) most = std::max(most, static_cast<int>(g.people.size()));
  const size_t A = static_cast<size_t>(most);
  // Per agent index, per replication, the column values.
  std::vector<std::vector<std::vector<double>>> values(A, std::vector<std::vector<double>>(kGroupColumns.size()));
  std::vector<int> scenes_with(A, 0);
  for (const auto& g : groups)
    for (size_t k = 0; k < g.people.size(); ++k) ++scenes_with[k];
  // Real figures do not depend on the replication.
  std::vector<std::vector<AgentFigures>> real_figures;
  for (const auto& g : groups) real_figures.push_back(agent_figures(g.people));

  for (int r = 0; r < o.group_replications; ++r) {
    const uint64_t seed = mix(o.seed, static_cast<uint64_t>(7000 + r));
    const auto captions = pick_captions(groups, seed);
    std::vector<PeopleMotion> generated(groups.size());
    // Scenes with the same number of people share a batch.
    for (int n = 1; n <= most; ++n) {
      std::vector<size_t> which;
      std::vector<std::string> prompts;
      std::vector<float> seconds;
      for (size_t s = 0; s < groups.size(); ++s)
        if (static_cast<int>(groups[s].people.size()) == n) {
          which.push_back(s);
          prompts.push_back(captions[s]);
          seconds.push_back(groups[s].seconds);
        }
      if (which.empty()) continue;
      auto made = maker.make(prompts, seconds, n, mix(seed, static_cast<uint64_t>(n)),
                             "generate groups of " + std::to_string(n));
      for (size_t i = 0; i < which.size(); ++i) generated[which[i]] = std::move(made[i]);
    }
    std::vector<PeopleMotion> generated_agents;
    std::vector<int> gen_scene, gen_index;
    for (size_t s = 0; s < generated.size(); ++s)
      for (size_t k = 0; k < generated[s].size(); ++k) {
        generated_agents.push_back({generated[s][k]});
        gen_scene.push_back(static_cast<int>(s));
        gen_index.push_back(static_cast<int>(k));
      }
    const Embeddings gen = evaluator.embed_motions(generated_agents);
    for (size_t k = 0; k < A; ++k) {
      std::vector<int> real_rows, gen_rows, real_groups, gen_groups;
      for (size_t i = 0; i < real_index.size(); ++i)
        if (real_index[i] == static_cast<int>(k)) {
          real_rows.push_back(static_cast<int>(i));
          real_groups.push_back(real_scene[i]);
        }
      for (size_t i = 0; i < gen_index.size(); ++i)
        if (gen_index[i] == static_cast<int>(k)) {
          gen_rows.push_back(static_cast<int>(i));
          gen_groups.push_back(gen_scene[i]);
        }
      double real_nn = nearest_distance(select_rows(real, real_rows), real, real_groups, real_scene);
      double gen_nn = nearest_distance(select_rows(gen, gen_rows), real, gen_groups, real_scene);
      AgentFigures real_mean, gen_mean;
      for (size_t s = 0; s < groups.size(); ++s) {
        if (k >= groups[s].people.size()) continue;
        auto g = agent_figures(generated[s])[k];
        const auto& re = real_figures[s][k];
        real_mean.spacing_m += re.spacing_m;
        real_mean.overlap_cm += re.overlap_cm;
        real_mean.foot_slide_cm += re.foot_slide_cm;
        gen_mean.spacing_m += g.spacing_m;
        gen_mean.overlap_cm += g.overlap_cm;
        gen_mean.foot_slide_cm += g.foot_slide_cm;
        gen_mean.bone_drift_cm += g.bone_drift_cm;
      }
      const double c = std::max(1, scenes_with[k]);
      std::vector<double> row = {static_cast<double>(scenes_with[k]), real_nn, gen_nn, real_mean.spacing_m / c,
                                 gen_mean.spacing_m / c, real_mean.overlap_cm / c, gen_mean.overlap_cm / c,
                                 real_mean.foot_slide_cm / c, gen_mean.foot_slide_cm / c, gen_mean.bone_drift_cm / c};
      for (size_t col = 0; col < row.size(); ++col) values[k][col].push_back(row[col]);
    }
  }
  for (size_t k = 0; k < A; ++k) {
    MetricTable::Row row{"agent " + std::to_string(k + 1), {}};
    for (const auto& v : values[k]) row.values.push_back(interval95(v));
    row.values[0].half_width = 0.0;
    table.rows.push_back(std::move(row));
  }
  return table;
}

std::string format_interval(const Interval& v, bool with_width) {
  if (std::isnan(v.mean)) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(std::abs(v.mean) >= 100 ? 1 : 3) << v.mean;
  if (with_width && v.half_width > 0) s << " ± " << std::setprecision(3) << v.half_width;
  return s.str();
}

// Characters, not bytes: "±" takes two bytes and one column.
size_t display_width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

std::string padded(const std::string& s, size_t width) {
  return s + std::string(width > display_width(s) ? width - display_width(s) : 0, ' ');
}

std::string data_folder(const std::string& corpus, const std::string& name) { return (fs::path(corpus) / name).string(); }

}  // namespace

std::string EvalReport::to_table() const {
  std::ostringstream out;
  for (const auto& [k, v] : facts) out << k << ": " << v << "\n";
  for (const auto& t : tables) {
    out << "\n" << t.title << "\n";
    std::vector<size_t> width(t.columns.size() + 1, 0);
    for (const auto& r : t.rows) width[0] = std::max(width[0], display_width(r.label));
    for (size_t c = 0; c < t.columns.size(); ++c) {
      width[c + 1] = display_width(t.columns[c]);
      for (const auto& r : t.rows) width[c + 1] = std::max(width[c + 1], display_width(format_interval(r.values[c], true)));
    }
    out << padded("", width[0]);
    for (size_t c = 0; c < t.columns.size(); ++c) out << "  " << padded(t.columns[c], width[c + 1]);
    out << "\n";
    for (const auto& r : t.rows) {
      out << padded(r.label, width[0]);
      for (size_t c = 0; c < t.columns.size(); ++c) out << "  " << padded(format_interval(r.values[c], true), width[c + 1]);
      out << "\n";
    }
  }
  return out.str();
}

std::string EvalReport::to_json() const {
  nlohmann::json j;
  for (const auto& [k, v] : facts) j["facts"][k] = v;
  j["tables"] = nlohmann::json::array();
  for (const auto& t : tables) {
    nlohmann::json jt = {{"name", t.name}, {"title", t.title}, {"columns", t.columns}, {"rows", nlohmann::json::array()}};
    for (const auto& r : t.rows) {
      nlohmann::json jr = {{"label", r.label}, {"values", nlohmann::json::object()}};
      for (size_t c = 0; c < t.columns.size(); ++c) {
        const auto& v = r.values[c];
        jr["values"][t.columns[c]] = std::isnan(v.mean) ? nlohmann::json(nullptr)
                                                        : nlohmann::json{{"mean", v.mean}, {"half_width", v.half_width}};
      }
      jt["rows"].push_back(jr);
    }
    j["tables"].push_back(jt);
  }
  return j.dump(2) + "\n";
}

std::string EvalReport::to_csv() const {
  std::ostringstream out;
  out << "table,row,column,mean,half_width\n";
  out << std::setprecision(8);
  for (const auto& t : tables)
    for (const auto& r : t.rows)
      for (size_t c = 0; c < t.columns.size(); ++c) {
        const auto& v = r.values[c];
        out << t.name << ",\"" << r.label << "\",\"" << t.columns[c] << "\",";
        if (std::isnan(v.mean)) out << ",\n";
        else out << v.mean << ',' << v.half_width << "\n";
      }
  return out.str();
}

EvalReport evaluate_model(const EvalOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (o.replications < 1) throw InvalidArgument("at least one replication is needed");
  if (o.group_replications < 1) throw InvalidArgument("at least one group replication is needed");
  if (o.mm_prompts > 0 && (o.mm_samples < 2 || o.mm_pairs < 1))
    throw InvalidArgument("MultiModality needs at least 2 samples per prompt and 1 pair");
  if (o.diversity_pairs < 1) throw InvalidArgument("Diversity needs at least one pair");
  if (!fs::is_directory(o.data)) throw DataError(o.data, "no such corpus folder");
  auto wanted = [&](const std::string& set) { return std::find(o.sets.begin(), o.sets.end(), set) != o.sets.end(); };
  for (const auto& set : o.sets)
    if (set != "single" && set != "pair" && set != "groups")
      throw InvalidArgument("unknown evaluation set '" + set + "' (expected single, pair or groups)");
  if (o.sets.empty()) throw InvalidArgument("no evaluation set chosen");
  auto generator = Generator::load(o.model);
  auto evaluator = MotionEvaluator::load(o.evaluator);
  SceneMaker maker(*generator, o);
  EvalOptions opts = o;
  if (opts.label.empty()) opts.label = fs::path(o.model).stem().string();
  // Real clips are cut where the evaluator stops looking, whatever the
  // model's own limit: every model is measured against the same clips.
  const EvaluatorConfig ec = evaluator->config();
  const float max_seconds = static_cast<float>(ec.max_frames) / ec.fps;

  EvalReport report;
  report.facts = {{"model", o.model}, {"evaluator", o.evaluator}, {"data", o.data}, {"split", o.split},
                  {"replications", std::to_string(o.replications)},
                  {"budget", std::to_string(o.pflow_low_steps) + "/" + std::to_string(o.pflow_high_steps) + "/" +
                                 std::to_string(o.sflow_steps) + ", guidance " + std::to_string(o.guidance).substr(0, 4) +
                                 " (S-Flow " + std::to_string(o.sflow_guidance).substr(0, 4) + ", both branches until t = " +
                                 std::to_string(o.sflow_guided_until).substr(0, 4) + ")"},
                  {"keep apart", o.keep_apart ? "yes" : "no"},
                  {"solved onto a skeleton", o.solve_skeleton ? "yes" : "no"},
                  {"precision", o.bf16 ? "bf16" : "fp32"}};
  MetricTable physics{"physics", "Physical metrics (lower is better; real motion for reference)", kPhysicsColumns, {}};
  MetricTable spacing{"pair_spacing",
                      "How near two people come, medians over scenes (touching: the real pair's wrists come within 15 cm; "
                      "hands meet: the share of scenes whose wrists do)",
                      kSpacingColumns, {}};
  // A Ground Truth row of real figures and the model's row of intervals over replications.
  auto add_rows = [&](MetricTable& table, const std::string& suffix, const std::vector<double>& real_figures,
                      const std::vector<std::vector<double>>& per_replication) {
    std::vector<Interval> real, gen;
    for (size_t c = 0; c < table.columns.size(); ++c) {
      std::vector<double> per_rep;
      for (const auto& rep : per_replication) per_rep.push_back(rep[c]);
      real.push_back({real_figures[c], 0.0});
      gen.push_back(std::isnan(per_rep[0]) ? Interval{kNaN, 0.0} : interval95(per_rep));
    }
    table.rows.push_back({"Ground Truth" + suffix, real});
    table.rows.push_back({opts.label + suffix, gen});
  };
  const std::string sets[2][3] = {
      {"humanml3d", "text_single", "Text to motion, one person (R-precision in batches of " + std::to_string(o.batch_singles) + ")"},
      {"interhuman", "text_pair", "Text to motion, two people (R-precision in batches of " + std::to_string(o.batch_pairs) + ")"}};
  for (int s = 0; s < 2; ++s) {
    if (!wanted(s == 0 ? "single" : "pair")) continue;
    const std::string folder = data_folder(o.data, sets[s][0]);
    if (!fs::is_directory(folder)) throw DataError(folder, "the corpus has no " + sets[s][0] + " folder");
    if (o.progress) o.progress("load " + sets[s][0], 0, 1);
    const int max_clips = s == 0 ? o.max_singles : o.max_pairs;
    auto clips = load_real(folder, o.split, maker.fps(), max_seconds, max_clips, mix(o.seed, s));
    report.facts.emplace_back(sets[s][0] + " clips", std::to_string(clips.size()));
    auto r = evaluate_set(opts, sets[s][1], sets[s][2], clips, s == 0 ? 1 : 2, s == 0 ? o.batch_singles : o.batch_pairs,
                          maker, *evaluator);
    report.tables.push_back(std::move(r.text));
    add_rows(physics, s == 0 ? ", one person" : ", two people", r.real_physics, r.generated_physics);
    if (s == 1) {
      add_rows(spacing, "", r.real_spacing, r.generated_spacing);
      report.facts.emplace_back("interhuman clips whose hands meet", std::to_string(r.touching_clips));
    }
  }
  if (!physics.rows.empty()) report.tables.push_back(std::move(physics));
  if (!spacing.rows.empty()) report.tables.push_back(std::move(spacing));
  const std::string group_folder = data_folder(o.data, "groups");
  if (wanted("groups") && o.max_groups != 0) {
    if (!fs::is_directory(group_folder)) throw DataError(group_folder, "the corpus has no groups folder");
    if (o.progress) o.progress("load groups", 0, 1);
    auto groups = load_real(group_folder, o.split, maker.fps(), max_seconds, o.max_groups, mix(o.seed, 3));
    report.facts.emplace_back("group scenes", std::to_string(groups.size()));
    if (!groups.empty()) report.tables.push_back(evaluate_groups(opts, groups, maker, *evaluator));
  }
  report.facts.emplace_back(
      "seconds", std::to_string(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()));
  return report;
}

EvalReport check_evaluator(const MotionEvaluator& evaluator, const std::vector<std::string>& data,
                           const std::string& split, int max_clips, int replications, uint64_t seed,
                           int batch_singles, int batch_pairs) {
  if (replications < 1) throw InvalidArgument("at least one replication is needed");
  EvalReport report;
  report.facts = {{"split", split}, {"replications", std::to_string(replications)}};
  const EvaluatorConfig c = evaluator.config();
  for (const auto& folder : corpus_data_sets(data)) {
    auto clips = load_real(folder, split, c.fps, static_cast<float>(c.max_frames) / c.fps, max_clips, seed);
    const bool pairs = !clips.empty() && clips[0].people.size() > 1;
    const int batch = pairs ? batch_pairs : batch_singles;
    report.facts.emplace_back(fs::path(folder).filename().string() + " clips", std::to_string(clips.size()));
    if (static_cast<int>(clips.size()) < batch)
      throw InvalidArgument(folder + ": " + std::to_string(clips.size()) + " clips do not fill one batch of " +
                            std::to_string(batch));
    const Embeddings real = evaluator.embed_motions(people_of(clips));
    std::vector<std::vector<double>> truth(5), shuffled(5), fid(1);
    for (int r = 0; r < replications; ++r) {
      const uint64_t s = mix(seed, static_cast<uint64_t>(r));
      auto captions = pick_captions(clips, s);
      auto rt = r_precision(real, evaluator.embed_texts(captions), batch, s + 1);
      std::mt19937_64 rng(s + 2);
      std::shuffle(captions.begin(), captions.end(), rng);
      auto rs = r_precision(real, evaluator.embed_texts(captions), batch, s + 1);
      auto [a, b] = halves(real.rows, s + 3);
      const std::vector<double> t = {rt.top1, rt.top2, rt.top3, rt.mm_dist}, sh = {rs.top1, rs.top2, rs.top3, rs.mm_dist};
      for (size_t k = 0; k < 4; ++k) {
        truth[k].push_back(t[k]);
        shuffled[k].push_back(sh[k]);
      }
      fid[0].push_back(frechet_distance(select_rows(real, a), select_rows(real, b)));
    }
    MetricTable table;
    table.name = pairs ? "evaluator_pairs" : "evaluator_single";
    table.title = std::string("Evaluator on real ") + (pairs ? "pairs" : "single people") + " (batches of " +
                  std::to_string(batch) + "; chance top-1 " + std::to_string(1.0 / batch).substr(0, 5) + ")";
    table.columns = {"R-top1", "R-top2", "R-top3", "MM Dist", "FID"};
    table.rows.push_back({"real motion, own captions (FID: two halves)",
                          {interval95(truth[0]), interval95(truth[1]), interval95(truth[2]), interval95(truth[3]),
                           interval95(fid[0])}});
    table.rows.push_back({"real motion, shuffled captions",
                          {interval95(shuffled[0]), interval95(shuffled[1]), interval95(shuffled[2]),
                           interval95(shuffled[3]), Interval{kNaN, 0.0}}});
    report.tables.push_back(std::move(table));
  }
  return report;
}

}  // namespace umf
