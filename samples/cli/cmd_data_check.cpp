// `umf data check DIR`: physical validity of a data set in the HumanML3D or
// InterHuman format, or of a corpus folder holding humanml3d/, interhuman/
// and groups/ subsets. Exits with kExitFailed when a threshold is exceeded.
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "progress_bar.h"
#include "umf/core/datasets.h"
#include "umf/core/error.h"
#include "umf/core/npy.h"
#include "umf/core/physics_check.h"

namespace umf::cli {
namespace {

struct CheckOptions {
  std::string dir;
  std::string split = "all";
  std::string json_out;
  int threads = 2;
  int max_clips = -1;
  bool report_only = false;
};

// The subsets to check: the corpus's three folders, or DIR itself.
std::vector<std::pair<std::string, std::string>> subsets_of(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<std::pair<std::string, std::string>> out;
  for (const char* name : {"humanml3d", "interhuman", "groups"})
    if (fs::is_directory(fs::path(dir) / name)) out.emplace_back(name, (fs::path(dir) / name).string());
  if (out.empty()) out.emplace_back(fs::path(dir).filename().string(), dir);
  return out;
}

void run_check(const CheckOptions& o) {
  if (!std::filesystem::is_directory(o.dir)) throw DataError(o.dir, "no such data-set folder");
  nlohmann::json all = nlohmann::json::object();
  bool failed = false;
  for (const auto& [name, path] : subsets_of(o.dir)) {
    LoadOptions load;
    load.split = o.split;
    load.max_clips = o.max_clips;
    // Measured at the stored rate: resampling would itself shorten bones.
    load.fps = native_fps(path);
    ProgressBar loading("[" + name + "] loading");
    load.progress = [&](int done, int total) { loading.update(static_cast<double>(done) / total); };
    auto clips = load_dataset(path, load);
    loading.finish();
    ProgressBar measuring("[" + name + "] measuring");
    auto report = summarize_physics(clips, o.threads, [&](int done, int total) {
      measuring.update(static_cast<double>(done) / total);
    });
    measuring.finish();
    std::cout << "== " << name << " (" << path << ")\n" << report.to_table();
    auto failures = report.failures();
    for (const auto& f : failures) std::cout << "  FAIL: " << f << "\n";
    if (failures.empty()) std::cout << "  all physical checks pass\n";
    failed = failed || !failures.empty();
    all[name] = nlohmann::json::parse(report.to_json());
    all[name]["failures"] = failures;
  }
  if (!o.json_out.empty()) write_file_atomic(o.json_out, all.dump(2) + "\n");
  if (failed && !o.report_only) throw CLI::RuntimeError(kExitFailed);
}

}  // namespace

void add_data_check_command(CLI::App& data) {
  auto o = std::make_shared<CheckOptions>();
  CLI::App* cmd = data.add_subcommand(
      "check", "Physical validity of a data set: bone-length drift, foot sliding, ground and body penetration, jerk");
  cmd->add_option("dir", o->dir, "Data-set folder (HumanML3D or InterHuman layout, or a corpus folder)")->required();
  cmd->add_option("--split", o->split, "Split to check: train, val, test or all")->capture_default_str();
  cmd->add_option("--json", o->json_out, "Also write the figures as JSON to this file");
  cmd->add_option("--threads", o->threads, "Worker threads")->capture_default_str()->check(CLI::Range(1, 64));
  cmd->add_option("--max-clips", o->max_clips, "Check at most this many clips per subset (-1: all)")->capture_default_str();
  cmd->add_flag("--report-only", o->report_only, "Exit 0 even when a threshold is exceeded");
  cmd->callback([o]() { run_check(*o); });
}

}  // namespace umf::cli
