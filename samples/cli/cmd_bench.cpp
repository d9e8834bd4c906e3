// `umf bench`: the paper's Table 4 on this machine (FLOPs and wall time per
// step budget) and the time for N agents, with the achieved GFLOP/s beside
// the machine's matrix-product throughput. Figures, not pass/fail.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <iostream>
#include <vector>

#include <CLI/CLI.hpp>
#include <torch/torch.h>

#include "bench_stats.h"
#include "commands.h"
#include "precision_option.h"
#include "umf/generator.h"
#include "umf/model/model_file.h"
#include "umf/model/pflow.h"
#include "number_checks.h"

namespace umf::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct BenchOptions {
  std::string model;
  float seconds = 10.0f;
  int repeats = 5;
  int threads = 2;
  std::string precision = "fp32";
  std::string prompt = "two people shake hands, then one walks away";
};

// Wall time of one generation and of its parts: P-Flow, the only part the
// pyramid changes, ends when the progress callback reports its last field
// evaluation done, under the stage name "P-Flow"; the S-Flow passes end
// where the decode begins; `after` is the decode, the solve and keeping
// people apart.
struct Timing {
  double total = 0.0, pflow = 0.0, sflow = 0.0, after = 0.0;
};

Timing timed_generation(const std::function<void()>& generate, std::function<void(float, const std::string&)>& progress) {
  const auto start = Clock::now();
  auto pflow_end = start, decode_start = start;
  progress = [&](float, const std::string& stage) {
    if (stage == "P-Flow") pflow_end = Clock::now();
    if (stage == "decode") decode_start = Clock::now();
  };
  generate();
  const auto end = Clock::now();
  progress = nullptr;
  auto seconds = [](Clock::time_point from, Clock::time_point to) { return std::chrono::duration<double>(to - from).count(); };
  return {seconds(start, end), seconds(start, pflow_end), seconds(pflow_end, decode_start), seconds(decode_start, end)};
}

Timing median_timing(const std::vector<Timing>& runs) {
  std::vector<double> total, pflow, sflow, after;
  for (const auto& r : runs) {
    total.push_back(r.total);
    pflow.push_back(r.pflow);
    sflow.push_back(r.sflow);
    after.push_back(r.after);
  }
  return {median(total), median(pflow), median(sflow), median(after)};
}

// FLOPs of a pre-norm transformer stack over n tokens (multiply-adds count 2).
double stack_flops(double n, double width, double ff, int layers) {
  double linear = 2.0 * n * (4.0 * width * width + 2.0 * width * ff);
  double attention = 2.0 * 2.0 * n * n * width;
  return layers * (linear + attention);
}

// One guided denoiser evaluation (conditional + unconditional) at `latent_tokens`.
double denoiser_flops(const UmfConfig& c, int layers, double latent_tokens, double text_tokens) {
  double n = 3.0 + text_tokens + latent_tokens;
  return 2.0 * (stack_flops(n, c.flow_width, c.flow_ff, layers) + 2.0 * 2.0 * latent_tokens * c.latent_dim * c.flow_width);
}

double decode_flops(const UmfConfig& c, double frames, int agents) {
  double n = c.latent_tokens + std::ceil(frames / c.vae_frame_patch);
  return agents * (stack_flops(n, c.vae_hidden, c.vae_ff, c.vae_layers) +
                   2.0 * n * c.vae_hidden * c.feature_dim * c.vae_frame_patch);
}

// Text tokens a flow step sees: a typical prompt has 12 with BOS/EOS; a
// pooled-text model feeds none of them.
int flow_text_tokens(const UmfConfig& c) { return c.flow_text_tokens ? 12 : 0; }
// Latent tokens at the lowest pyramid resolution (each stage halves the grid side).
int coarse_tokens(const UmfConfig& c) { return c.latent_tokens >> (2 * (c.pyramid_stages - 1)); }

// S-Flow's Euler steps that evaluate both guidance branches: those that start
// before `guided_until` of the path, and the first in any case.
int sflow_guided_steps(int sflow, double guided_until) {
  FlowSampleOptions o;
  o.guided_until = guided_until;
  int guided = 0;
  for (int m = 0; m < sflow; ++m) guided += o.guides_both_branches(static_cast<double>(m) / sflow);
  return std::max(1, guided);
}

double budget_flops(const UmfConfig& c, int low, int high, int sflow, int agents, double frames,
                    double sflow_guided_until) {
  const double text = flow_text_tokens(c);
  const double coarse = coarse_tokens(c);
  double f = low * denoiser_flops(c, c.pflow_layers, low > 0 ? coarse : c.latent_tokens, text) +
             high * denoiser_flops(c, c.pflow_layers, c.latent_tokens, text);
  // A step after the guided part runs the conditional branch alone: half the rows.
  const int guided = sflow_guided_steps(sflow, sflow_guided_until);
  f += (agents - 1) * (guided + 0.5 * (sflow - guided)) * denoiser_flops(c, c.sflow_layers, c.latent_tokens, text);
  return f + decode_flops(c, frames, agents);
}

double matmul_gflops() {
  torch::InferenceMode guard;
  auto a = torch::randn({1024, 1024}), b = torch::randn({1024, 1024});
  std::vector<double> times;
  for (int i = 0; i < 7; ++i) {
    auto t0 = Clock::now();
    auto c = torch::mm(a, b);
    times.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return 2.0 * 1024.0 * 1024.0 * 1024.0 / median(times) / 1e9;
}

// Milliseconds of one denoiser input projection (width -> 3 width) over `rows`
// rows: what a pyramid step's matrix products look like. Small products pay a
// cost per call (reading and packing the weights) that rows do not share.
double projection_ms(int64_t rows, int64_t width, torch::ScalarType dtype) {
  torch::InferenceMode guard;
  auto x = torch::randn({rows, width}).to(dtype), w = torch::randn({3 * width, width}).to(dtype),
       b = torch::randn({3 * width}).to(dtype);
  std::vector<double> times;
  for (int i = 0; i < 400; ++i) {
    auto t0 = Clock::now();
    auto y = torch::linear(x, w, b);
    times.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return median(times);
}

void run_bench(const BenchOptions& o) {
  torch::set_num_threads(o.threads);
  const std::string path = o.model.empty() ? default_model_path() : o.model;
  auto generator = Generator::load(path);
  const UmfConfig config = load_model(path).metadata.config;
  const double frames = std::round(o.seconds * config.fps);
  const bool bf16 = o.precision == "bf16";
  const float guided_until = default_generate_params().sflow_guided_until;
  auto params_of = [&](int low, int high, int sflow, int agents, bool keep_apart = true, bool packed = true,
                       float sflow_guided_until = default_generate_params().sflow_guided_until) {
    GenerateParams p = default_generate_params();
    p.sflow_guided_until = sflow_guided_until;
    p.bf16 = bf16;
    p.packed_weights = packed;
    p.keep_apart = keep_apart;
    p.prompt = o.prompt;
    p.agents = agents;
    p.seconds = o.seconds;
    p.pflow_low_steps = low;
    p.pflow_high_steps = high;
    p.sflow_steps = sflow;
    return p;
  };
  // Settings compared with each other run in turn, one run of each per
  // round, so that the machine's drift (it is shared) falls on all alike. A
  // setting is one scene or a batch of scenes generated in one pass.
  auto time_batches = [&](std::vector<std::vector<GenerateParams>> settings, int rounds) {
    for (const auto& batch : settings) generator->generate_batch(batch);  // warm-up
    std::vector<std::vector<Timing>> runs(settings.size());
    for (int r = 0; r < rounds; ++r)
      for (size_t i = 0; i < settings.size(); ++i) {
        std::vector<GenerateParams>& batch = settings[i];
        batch.front().seed = static_cast<uint64_t>(r);
        runs[i].push_back(timed_generation([&]() { generator->generate_batch(batch); }, batch.front().progress));
      }
    std::vector<Timing> medians;
    for (const auto& r : runs) medians.push_back(median_timing(r));
    return medians;
  };
  auto time_interleaved = [&](const std::vector<GenerateParams>& settings) {
    std::vector<std::vector<GenerateParams>> single;
    for (const auto& p : settings) single.push_back({p});
    return time_batches(single, o.repeats);
  };
  auto time_of = [&](int low, int high, int sflow, int agents, bool keep_apart = true) {
    return time_interleaved({params_of(low, high, sflow, agents, keep_apart)}).front();
  };

  const double machine = matmul_gflops();
  std::printf("model %s, %.0f s of motion (%.0f frames), %d threads, %s, median of %d runs\n", path.c_str(),
              o.seconds, frames, o.threads, bf16 ? "bf16 matrix products" : "fp32", o.repeats);
  std::printf("machine: 1024 x 1024 matmul %.1f GFLOP/s\n", machine);
  {
    // Rows of one guided step: (prefix + latent tokens) x 2 for guidance.
    const int64_t low_rows = 2 * (3 + flow_text_tokens(config) + coarse_tokens(config));
    const int64_t full_rows = 2 * (3 + flow_text_tokens(config) + config.latent_tokens);
    for (auto dtype : {torch::kFloat, torch::kBFloat16}) {
      const double low_ms = projection_ms(low_rows, config.flow_width, dtype),
                   full_ms = projection_ms(full_rows, config.flow_width, dtype);
      std::printf("one %d -> %d projection, %s: %ld rows (low resolution) %.3f ms, %ld rows (full) %.3f ms: "
                  "%.2fx the rows for %.2fx the time\n",
                  config.flow_width, 3 * config.flow_width, dtype == torch::kFloat ? "fp32" : "bf16",
                  static_cast<long>(low_rows), low_ms, static_cast<long>(full_rows), full_ms,
                  static_cast<double>(full_rows) / low_rows, full_ms / low_ms);
    }
    std::printf("\n");
  }
  std::printf("Step budgets, N = 2 (Table 4 of the paper)\n");
  std::printf("  %-22s %10s %10s %10s %12s %12s %12s\n", "P-Flow low/high, S-Flow", "GFLOPs", "time (s)", "GFLOP/s",
              "vs 0/50/10", "P-Flow (s)", "vs 0/50");
  struct Budget {
    int low, high, sflow;
  };
  const std::vector<Budget> budgets = {{45, 5, 10}, {0, 50, 10}, {5, 5, 10}, {25, 25, 10}};
  // The first two budgets again on libtorch's linear, which repacks every
  // weight matrix on every product (what generation ran before packing).
  std::vector<GenerateParams> settings;
  for (const auto& b : budgets) settings.push_back(params_of(b.low, b.high, b.sflow, 2));
  const bool compare_plain = !bf16;
  if (compare_plain)
    for (int i = 0; i < 2; ++i) settings.push_back(params_of(budgets[i].low, budgets[i].high, budgets[i].sflow, 2, true, false));
  const std::vector<Timing> times = time_interleaved(settings);
  const Timing full = times[1];
  for (size_t i = 0; i < budgets.size(); ++i) {
    const Budget& b = budgets[i];
    const Timing& t = times[i];
    double gf = budget_flops(config, b.low, b.high, b.sflow, 2, frames, guided_until) / 1e9;
    char name[32];
    std::snprintf(name, sizeof name, "%d/%d/%d", b.low, b.high, b.sflow);
    std::printf("  %-22s %10.2f %10.3f %10.1f %11.2fx %12.3f %11.2fx\n", name, gf, t.total, gf / t.total,
                full.total / t.total, t.pflow, full.pflow / t.pflow);
  }
  if (compare_plain) {
    const Timing &plain_pyramid = times[4], &plain_full = times[5];
    std::printf("  on libtorch's linear: 45/5/10 %.3f s (P-Flow %.3f s), 0/50/10 %.3f s (P-Flow %.3f s); packed weights "
                "%.2fx and %.2fx faster; P-Flow's pyramid %.2fx\n",
                plain_pyramid.total, plain_pyramid.pflow, plain_full.total, plain_full.pflow,
                plain_pyramid.total / times[0].total, plain_full.total / full.total,
                plain_full.pflow / plain_pyramid.pflow);
  }
  // "P-Flow (s)" is the first person's sampling, the part the pyramid changes;
  // S-Flow's 10 steps, the decode, the solve and keeping apart cost the same
  // under every budget. N = 1 leaves out S-Flow altogether.
  const std::vector<Timing> alone = time_interleaved({params_of(45, 5, 10, 1), params_of(0, 50, 10, 1)});
  std::printf("  N = 1: 45/5 %.3f s, 0/50 %.3f s, %.2fx\n", alone[0].total, alone[1].total, alone[1].total / alone[0].total);
  std::printf("\nAgents, budget 45/5/10\n  %-8s %10s %14s %10s %24s\n", "N", "time (s)", "per extra (s)", "GFLOP/s",
              "libtorch's linear (s)");
  // Every N (and its libtorch-linear twin) in one interleaved set: the
  // per-person cost is a difference of these medians.
  std::vector<int> agent_counts;
  for (int n : {1, 2, 4, 10})
    if (n <= generator->info().max_agents) agent_counts.push_back(n);
  std::vector<GenerateParams> agent_settings;
  for (int n : agent_counts) {
    agent_settings.push_back(params_of(45, 5, 10, n));
    if (compare_plain) agent_settings.push_back(params_of(45, 5, 10, n, true, false));
  }
  const std::vector<Timing> agent_times = time_interleaved(agent_settings);
  const size_t per_count = compare_plain ? 2 : 1;
  double t2 = 0.0, previous = 0.0;
  int previous_n = 0;
  std::string shares;  // each further person's cost as a share of N = 2, step by step from N = 2
  for (size_t i = 0; i < agent_counts.size(); ++i) {
    const int n = agent_counts[i];
    const double t = agent_times[i * per_count].total;
    if (n == 2) t2 = t;
    double per_extra = previous_n > 0 ? (t - previous) / (n - previous_n) : 0.0;
    if (previous_n >= 2 && t2 > 0.0) {
      char share[96];
      std::snprintf(share, sizeof share, "%s%.1f%% from N = %d to %d", shares.empty() ? "" : ", ",
                    100.0 * per_extra / t2, previous_n, n);
      shares += share;
    }
    double gf = budget_flops(config, 45, 5, 10, n, frames, guided_until) / 1e9;
    std::printf("  %-8d %10.3f %14.3f %10.1f %24.3f\n", n, t, per_extra, gf / t,
                compare_plain ? agent_times[i * per_count + 1].total : 0.0);
    previous = t;
    previous_n = n;
  }
  // Where the largest step's further person goes: its S-Flow pass, and its
  // share of the decode, the solve and keeping people apart.
  if (agent_counts.size() >= 2) {
    const size_t last = agent_counts.size() - 1;
    const Timing &from = agent_times[(last - 1) * per_count], &to = agent_times[last * per_count];
    const int step = agent_counts[last] - agent_counts[last - 1];
    std::printf("  each further person from N = %d to %d: S-Flow %.4f s, decode, solve and keeping apart %.4f s\n",
                agent_counts[last - 1], agent_counts[last], (to.sflow - from.sflow) / step,
                (to.after - from.after) / step);
  }
  if (t2 > 0.0) std::printf("\nN = 2 takes %.3f s (target 0.6 s)\n", t2);
  if (!shares.empty()) std::printf("each further person adds, of the N = 2 time: %s (target under 30%%)\n", shares.c_str());
  // The same with both guidance branches at every S-Flow step: what holding
  // their difference over the rest of the path saves, measured in turn.
  if (agent_counts.size() >= 3 && agent_counts[1] == 2 && guided_until < 1.0f) {
    const int from_n = agent_counts[agent_counts.size() - 2], to_n = agent_counts.back();
    std::vector<GenerateParams> pairs;
    for (int n : {2, from_n, to_n}) {
      pairs.push_back(params_of(45, 5, 10, n));
      pairs.push_back(params_of(45, 5, 10, n, true, true, 1.0f));
    }
    const std::vector<Timing> t = time_interleaved(pairs);
    auto share = [&](int k) { return 100.0 * (t[4 + k].total - t[2 + k].total) / (to_n - from_n) / t[k].total; };
    std::printf("S-Flow guided until t = %.2f (%d of its 10 steps evaluate both branches): N = 2 %.3f s, each further "
                "person from N = %d to %d %.1f%% of it; with both branches at every step (--sflow-guided-until 1) "
                "%.3f s and %.1f%%\n",
                guided_until, sflow_guided_steps(10, guided_until), t[0].total, from_n, to_n, share(0), t[1].total,
                share(1));
  }
  // Keeping people apart runs after the networks; its cost grows with the
  // number of close pairs, so it is shown at the largest N.
  const int most = std::min(10, generator->info().max_agents);
  const std::vector<Timing> crowd = time_interleaved({params_of(45, 5, 10, most), params_of(45, 5, 10, most, false)});
  const double with_separation = crowd[0].total, without = crowd[1].total;
  std::printf("N = %d: %.3f s, of which keeping people apart %.3f s (%.3f s with --no-keep-apart)\n", most,
              with_separation, with_separation - without, without);

  // Many scenes in one pass (what `umf eval` and batch jobs do). With one
  // scene a low-resolution step multiplies matrices of 14 rows, too small for
  // the BLAS to run near its peak; many scenes show the pyramid where the
  // step time follows the FLOPs.
  std::printf("\nScenes per pass, N = 2\n  %-8s %14s %14s %12s %14s %12s %16s\n", "scenes", "45/5/10 (s)",
              "per scene (s)", "vs one pass", "0/50/10 (s)", "pyramid", "P-Flow pyramid");
  const double single = t2 > 0.0 ? t2 : time_of(45, 5, 10, 2).total;
  for (int scenes : {8, 32}) {
    const std::vector<Timing> t =
        time_batches({std::vector<GenerateParams>(static_cast<size_t>(scenes), params_of(45, 5, 10, 2)),
                      std::vector<GenerateParams>(static_cast<size_t>(scenes), params_of(0, 50, 10, 2))},
                     std::max(1, o.repeats / 2));
    const Timing &pyramid = t[0], &full_batch = t[1];
    std::printf("  %-8d %14.3f %14.3f %11.2fx %14.3f %11.2fx %15.2fx\n", scenes, pyramid.total,
                pyramid.total / scenes, single / (pyramid.total / scenes), full_batch.total,
                full_batch.total / pyramid.total, full_batch.pflow / pyramid.pflow);
  }
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand("bench", "Time generation per step budget and per number of agents");
  cmd->add_option("--model", o->model, "Model file (default: the embedded default)");
  cmd->add_option("--seconds", o->seconds, "Seconds of motion per run")->capture_default_str();
  cmd->add_option("--repeats", o->repeats, "Timed runs per figure (the median is printed)")->capture_default_str();
  cmd->add_option("--threads", o->threads, "CPU threads")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--prompt", o->prompt, "Prompt used for every run")->capture_default_str();
  add_precision_option(cmd, o->precision, "fp32, or bf16: matrix products in bfloat16");
  cmd->callback([o]() { run_bench(*o); });
}

}  // namespace umf::cli
