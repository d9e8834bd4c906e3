// `umf bench-apart`: keeping people apart on generated groups and crowds.
// Each prompt is generated with the keep-apart step off, then
// separate_agents runs on it alone: how often it settles, what it leaves
// too close, how far and how fast it moves people, and how long it takes.
// Figures (medians and worst cases), not pass/fail.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench_stats.h"
#include "commands.h"
#include "umf/generator.h"
#include "umf/retarget/agent_separation.h"

namespace umf::cli {
namespace {

struct BenchApartOptions {
  std::string model;
  int seeds = 10;
  int threads = 2;
  float seconds = 10.0f;
};

struct Case {
  const char* prompt;
  int agents;
};

// Groups from two people to a crowd of ten: the small ones are what most
// users ask for, the large ones where people end up pressed together.
const std::vector<Case> kCases = {{"two people walk towards each other and pass", 2},
                                  {"two people shake hands, then a third walks up and waves", 3},
                                  {"four friends stand and talk together", 4},
                                  {"five people walk past each other", 5},
                                  {"six people mingle at a party", 6},
                                  {"eight people walk across a square", 8},
                                  {"a crowd of ten people walk around", 10}};

glm::vec2 horizontal(const glm::vec3& v) { return glm::vec2(v.x, v.z); }

void run_bench_apart(const BenchApartOptions& o) {
  const std::string path = o.model.empty() ? default_model_path() : o.model;
  auto generator = Generator::load(path);
  const int most = generator->info().max_agents;
  const SeparationOptions separation = [&] {
    SeparationOptions s;
    s.threads = o.threads;
    return s;
  }();
  std::printf("model %s, %.0f s of motion, seeds 0-%d, %d threads\n", path.c_str(), o.seconds, o.seeds - 1, o.threads);
  std::printf("a pair is too close when its trunks come nearer than its clearance (%.0f cm for the first two, %.0f cm "
              "for anyone later) by more than %.1f cm\n\n",
              100.0 * separation.clearance_m, 100.0 * separation.later_agent_clearance_m, 100.0 * separation.tolerance_m);
  std::printf("  %-3s %-10s %-12s %-10s %-12s %-11s %-11s %-13s %-9s  %s\n", "N", "settled", "overlapping", "too close",
              "worst left", "mean move", "most moved", "fastest move", "time", "prompt");
  std::printf("  %-3s %-10s %-12s %-10s %-12s %-11s %-11s %-13s %-9s\n", "", "(scenes)", "(scenes)", "(pairs)", "(cm)", "(cm)",
              "(m)", "(m/s, median)", "(ms)");
  for (const Case& c : kCases) {
    if (c.agents > most) continue;
    int settled = 0, overlapping = 0, too_close = 0;
    double worst_left = 0.0, most_moved = 0.0;
    std::vector<double> times, mean_moves, fastest;
    for (int seed = 0; seed < o.seeds; ++seed) {
      GenerateParams p = default_generate_params();
      p.prompt = c.prompt;
      p.agents = c.agents;
      p.seconds = o.seconds;
      p.seed = static_cast<uint64_t>(seed);
      p.threads = o.threads;
      p.keep_apart = false;
      const Scene generated = generator->generate(p);
      Scene scene = generated;
      const auto start = std::chrono::steady_clock::now();
      const SeparationReport report = separate_agents(scene, separation);
      times.push_back(1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      settled += report.converged;
      most_moved = std::max(most_moved, report.largest_shift_m);

      // What is left, measured on the result rather than taken from the report.
      double deepest = 0.0;
      for (size_t a = 0; a < scene.agents.size(); ++a)
        for (size_t b = a + 1; b < scene.agents.size(); ++b) {
          const double clearance = b >= 2 ? separation.later_agent_clearance_m : separation.clearance_m;
          double closest = 1e9;
          for (int t = 0; t < scene.num_frames(); ++t)
            closest = std::min(closest, trunk_gap(scene.agents[a].joints.frames[t], scene.agents[b].joints.frames[t]));
          too_close += closest < clearance - separation.tolerance_m;
          worst_left = std::max(worst_left, clearance - closest);
          deepest = std::max(deepest, -closest);
        }
      overlapping += deepest > 0.0;

      // How far and how fast the pelvises were moved (every joint moves with them).
      double moved = 0.0, fastest_here = 0.0;
      for (size_t k = 0; k < scene.agents.size(); ++k)
        for (int t = 0; t < scene.num_frames(); ++t) {
          const glm::vec2 shift = horizontal(scene.agents[k].joints.frames[t][0] - generated.agents[k].joints.frames[t][0]);
          moved += glm::length(shift);
          if (t == 0) continue;
          const glm::vec2 before =
              horizontal(scene.agents[k].joints.frames[t - 1][0] - generated.agents[k].joints.frames[t - 1][0]);
          fastest_here = std::max(fastest_here, static_cast<double>(glm::length(shift - before)) * scene.fps);
        }
      mean_moves.push_back(moved / (static_cast<double>(scene.agents.size()) * scene.num_frames()));
      fastest.push_back(fastest_here);
    }
    char settled_text[32], overlapping_text[32];
    std::snprintf(settled_text, sizeof settled_text, "%d / %d", settled, o.seeds);
    std::snprintf(overlapping_text, sizeof overlapping_text, "%d / %d", overlapping, o.seeds);
    std::printf("  %-3d %-10s %-12s %-10d %-12.1f %-11.1f %-11.2f %-13.2f %-9.1f  %s\n", c.agents, settled_text, overlapping_text,
                too_close, 100.0 * std::max(0.0, worst_left), 100.0 * median(mean_moves), most_moved, median(fastest),
                median(times), c.prompt);
  }
  std::printf("\nsettled: no pair closer than its clearance by more than the tolerance. overlapping: trunks still "
              "interpenetrate. mean move: the median scene's mean pelvis shift; most moved: the largest shift of any "
              "scene; fastest move: the median scene's fastest change of shift; time: separate_agents alone, median.\n");
}

}  // namespace

void add_bench_apart_command(CLI::App& app) {
  auto o = std::make_shared<BenchApartOptions>();
  CLI::App* cmd = app.add_subcommand("bench-apart", "Keeping people apart on generated groups and crowds (figures)");
  cmd->add_option("--model", o->model, "Model file (default: the embedded default)");
  cmd->add_option("--seeds", o->seeds, "Scenes per prompt (seeds 0 to N-1)")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--threads", o->threads, "CPU threads")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--seconds", o->seconds, "Seconds of motion per scene")->capture_default_str();
  cmd->callback([o]() { run_bench_apart(*o); });
}

}  // namespace umf::cli
