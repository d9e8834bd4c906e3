// Training of the evaluator: symmetric InfoNCE between motion and caption
// embeddings, single-person and two-person batches in turn, AdamW with warm-up
// and cosine decay, atomic checkpoints and resume, a loss log.
#include <chrono>
#include <memory>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "evaluator_net.h"
#include "umf/atomic_file.h"
#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/seed_mix.h"
#include "umf/eval/evaluator.h"

namespace umf {
namespace fs = std::filesystem;
namespace {

struct EvalClip {
  torch::Tensor tokens;               // [people, L, F], the data set's person order
  torch::Tensor swapped;              // two people: the other order (defined only then)
  std::vector<std::string> captions;
};

void load_clips(const EvaluatorTrainOptions& o, std::vector<EvalClip>& singles, std::vector<EvalClip>& pairs) {
  for (const auto& folder : corpus_data_sets(o.data)) {
    LoadOptions load;
    load.split = "train";
    load.fps = o.config.fps;
    load.max_clips = o.max_clips;
    load.min_seconds = static_cast<float>(o.config.frame_patch * 2) / o.config.fps;
    load.max_seconds = static_cast<float>(o.config.max_frames) / o.config.fps;
    if (o.progress) load.progress = [&](int done, int) { o.progress(done, -1, 0.0, 0.0); };
    for (const auto& clip : load_dataset(folder, load)) {
      if (clip.people.empty() || static_cast<int>(clip.people.size()) > o.config.max_people || clip.captions.empty())
        continue;
      PeopleMotion people;
      for (const auto& f : clip.people) people.push_back(positions_from_features(f, clip.fps));
      EvalClip c;
      c.tokens = evaluator_motion_tokens(people, o.config);
      // Generated pairs come in either order: the evaluator learns both.
      if (people.size() == 2) c.swapped = evaluator_motion_tokens({people[1], people[0]}, o.config);
      for (const auto& cap : clip.captions) c.captions.push_back(cap.text);
      (people.size() == 1 ? singles : pairs).push_back(std::move(c));
    }
  }
}

double learning_rate(double base, int step, int total, int warmup) {
  if (step < warmup) return base * (step + 1) / warmup;
  double progress = static_cast<double>(step - warmup) / std::max(1, total - warmup);
  return base * 0.5 * (1.0 + std::cos(M_PI * progress));
}

uint64_t step_seed(uint64_t seed, int step) { return mix_seed(seed, static_cast<uint64_t>(step), 0x2545F4914F6CDD1Dull); }

void save_checkpoint(const std::string& path, EvaluatorNet& net, torch::optim::Optimizer& optimizer,
                     const nlohmann::json& state) {
  torch::serialize::OutputArchive archive, weights, opt;
  net->save(weights);
  optimizer.save(opt);
  archive.write("model", weights);
  archive.write("optimizer", opt);
  archive.write("state", c10::IValue(state.dump()));
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_file_atomic(path, bytes.str());
}

// The configuration a run trains: the options', or the initial evaluator's.
EvaluatorConfig init_config(const EvaluatorTrainOptions& o) {
  EvaluatorConfig c = o.init_from.empty() ? o.config : load_evaluator(o.init_from).net->config;
  c.vocab_size = 0;
  return c;
}

}  // namespace

EvaluatorTrainSummary train_evaluator(const EvaluatorTrainOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (o.data.empty()) throw InvalidArgument("no training data given");
  if (o.work_dir.empty()) throw InvalidArgument("no work folder given for checkpoints");
  if (o.out.empty()) throw InvalidArgument("no output evaluator path given");
  if (o.steps < 1 || o.batch < 2) throw InvalidArgument("the evaluator needs at least one step and a batch of 2");
  fs::create_directories(o.work_dir);
  const std::string checkpoint = (fs::path(o.work_dir) / "checkpoint.pt").string();
  if (fs::exists(checkpoint) && !o.resume)
    throw InvalidArgument(checkpoint + " exists: pass --resume to continue it, or choose another work folder");
  if (o.resume && !fs::exists(checkpoint)) throw InvalidArgument(checkpoint + " does not exist: nothing to resume");
  if (o.threads > 0) torch::set_num_threads(o.threads);

  std::vector<EvalClip> singles, pairs;
  load_clips(o, singles, pairs);
  if (singles.size() < static_cast<size_t>(o.batch) && pairs.size() < static_cast<size_t>(o.batch))
    throw InvalidArgument("too few training clips for a batch of " + std::to_string(o.batch));
  std::vector<std::string> texts;
  for (const auto* set : {&singles, &pairs})
    for (const auto& c : *set) texts.insert(texts.end(), c.captions.begin(), c.captions.end());

  int start_step = 0;
  double earlier_seconds = 0.0;
  std::unique_ptr<LoadedEvaluator> init;
  if (!o.init_from.empty() && !o.resume) init = std::make_unique<LoadedEvaluator>(load_evaluator(o.init_from));
  Vocabulary vocabulary = init ? init->vocabulary : Vocabulary::build(texts, 2);
  torch::serialize::InputArchive resumed;
  if (o.resume) {
    c10::IValue state;
    try {
      resumed.load_from(checkpoint);
    } catch (const c10::Error&) {
      throw DataError(checkpoint, "checkpoint is not readable (truncated or foreign file)");
    }
    if (!resumed.try_read("state", state) || !state.isString()) throw DataError(checkpoint, "checkpoint has no state");
    auto j = nlohmann::json::parse(state.toStringRef());
    start_step = j.at("step").get<int>();
    earlier_seconds = j.at("seconds").get<double>();
    vocabulary = Vocabulary::from_json(j.at("vocabulary"));
    EvaluatorConfig saved = j.at("config").get<EvaluatorConfig>();
    saved.vocab_size = 0;
    if (nlohmann::json(saved) != nlohmann::json(init_config(o)))
      throw InvalidArgument(checkpoint + " was written with another evaluator configuration: resume with the same one");
  }
  EvaluatorConfig config = init ? init->net->config : init_config(o);
  config.vocab_size = static_cast<int>(vocabulary.size());
  torch::manual_seed(o.seed);
  EvaluatorNet net(config);
  net->train();
  torch::optim::AdamW optimizer(net->parameters(), torch::optim::AdamWOptions(o.lr).weight_decay(o.weight_decay));
  if (o.resume) {
    torch::serialize::InputArchive weights, opt;
    if (!resumed.try_read("model", weights) || !resumed.try_read("optimizer", opt))
      throw DataError(checkpoint, "checkpoint has no weights");
    net->load(weights);
    optimizer.load(opt);
  } else if (init) {
    torch::NoGradGuard no_grad;
    auto source = init->net->named_parameters();
    for (auto& p : net->named_parameters()) p.value().copy_(source[p.key()]);
  }
  auto elapsed = [&]() {
    return earlier_seconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };

  // A resumed log keeps the rows before the checkpoint's step only (rows
  // written after it, before an interruption, are computed again).
  const std::string log_path = (fs::path(o.work_dir) / "loss_evaluator.csv").string();
  std::vector<std::string> kept;
  if (start_step > 0) {
    std::ifstream old(log_path);
    std::string line;
    while (std::getline(old, line))
      if (kept.empty() || std::stoi(line.substr(0, line.find(','))) < start_step) kept.push_back(line);
  }
  std::ofstream log(log_path, std::ios::trunc);
  if (!log) throw DataError(log_path, "cannot write the loss log");
  if (kept.empty()) kept.push_back("step,loss,accuracy,batch_people,lr,elapsed_s");
  for (const auto& line : kept) log << line << '\n';

  EvaluatorTrainSummary summary;
  summary.single_clips = static_cast<int>(singles.size());
  summary.pair_clips = static_cast<int>(pairs.size());
  const int warmup = std::min(200, o.steps / 10 + 1);
  double last_loss = 0.0;
  for (int step = start_step; step < o.steps; ++step) {
    auto state = [&](int s) {
      EvaluatorConfig saved = config;
      saved.vocab_size = 0;
      return nlohmann::json{
          {"step", s}, {"seconds", elapsed()}, {"vocabulary", vocabulary.to_json()}, {"config", saved}};
    };
    if (o.stop && o.stop->load()) {
      save_checkpoint(checkpoint, net, optimizer, state(step));
      summary.steps = step;
      summary.seconds = elapsed();
      return summary;
    }
    std::mt19937_64 rng(step_seed(o.seed, step));
    torch::manual_seed(step_seed(o.seed + 1, step));
    // Steps alternate between the sets; a set too small for a batch is skipped.
    const bool use_pairs = singles.size() < static_cast<size_t>(o.batch) ||
                           (step % 2 == 1 && pairs.size() >= static_cast<size_t>(o.batch));
    const auto& set = use_pairs ? pairs : singles;
    std::vector<size_t> order(set.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    for (int b = 0; b < o.batch; ++b)  // partial Fisher-Yates: a batch of distinct clips
      std::swap(order[static_cast<size_t>(b)],
                order[std::uniform_int_distribution<size_t>(static_cast<size_t>(b), order.size() - 1)(rng)]);
    std::vector<torch::Tensor> motions;
    std::vector<std::string> captions;
    for (int b = 0; b < o.batch; ++b) {
      const auto& clip = set[order[static_cast<size_t>(b)]];
      const bool swap = clip.swapped.defined() && std::bernoulli_distribution(0.5)(rng);
      motions.push_back(swap ? clip.swapped : clip.tokens);
      captions.push_back(clip.captions[std::uniform_int_distribution<size_t>(0, clip.captions.size() - 1)(rng)]);
    }
    const double lr = learning_rate(o.lr, step, o.steps, warmup);
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);

    auto m = net->embed_motion(motions);
    auto t = net->embed_text(evaluator_text_ids(vocabulary, captions, config.text_max_len));
    auto logits = m.matmul(t.t()) / o.temperature;
    // Another clip with the very same caption is no negative.
    auto same = torch::zeros({o.batch, o.batch}, torch::kBool);
    for (int i = 0; i < o.batch; ++i)
      for (int j = 0; j < o.batch; ++j)
        if (i != j && captions[static_cast<size_t>(i)] == captions[static_cast<size_t>(j)]) same[i][j] = true;
    logits = logits.masked_fill(same, -1e9);
    auto target = torch::arange(o.batch, torch::kLong);
    auto loss = 0.5 * (torch::nn::functional::cross_entropy(logits, target) +
                       torch::nn::functional::cross_entropy(logits.t(), target));
    optimizer.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(net->parameters(), 1.0);
    optimizer.step();
    last_loss = loss.item<double>();
    if (!std::isfinite(last_loss))
      throw Error("evaluator training diverged at step " + std::to_string(step) + " (loss is not finite)");
    const double accuracy = logits.argmax(1).eq(target).to(torch::kFloat).mean().item<double>();
    log << step << ',' << last_loss << ',' << accuracy << ',' << (use_pairs ? 2 : 1) << ',' << lr << ','
        << elapsed() << '\n';
    if (o.progress) o.progress(step + 1, o.steps, last_loss, elapsed());
    if ((step + 1) % o.checkpoint_every == 0 && step + 1 < o.steps) {
      log.flush();
      save_checkpoint(checkpoint, net, optimizer, state(step + 1));
    }
  }
  log.flush();
  net->eval();
  nlohmann::json training = {{"steps", o.steps},         {"batch", o.batch},
                             {"lr", o.lr},               {"temperature", o.temperature},
                             {"final_loss", last_loss},  {"seconds", elapsed()},
                             {"single_clips", singles.size()}, {"pair_clips", pairs.size()},
                             {"data", o.data},           {"seed", o.seed},
                             {"init_from", o.init_from}};
  if (init && init->training.is_object()) training["initial_training"] = init->training;
  save_evaluator(o.out, net, vocabulary, training);
  summary.finished = true;
  summary.steps = o.steps;
  summary.final_loss = last_loss;
  summary.seconds = elapsed();
  return summary;
}

}  // namespace umf
