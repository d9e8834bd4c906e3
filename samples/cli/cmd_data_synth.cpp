// `umf data synth`: generates the procedural choreography corpus.
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "number_checks.h"
#include "progress_bar.h"
#include "umf/core/choreography.h"

namespace umf::cli {

void add_data_synth_command(CLI::App& data) {
  auto options = std::make_shared<CorpusOptions>();
  CLI::App* cmd = data.add_subcommand("synth", "Generate the synthetic corpus (HumanML3D singles, InterHuman pairs, groups)");
  cmd->add_option("--out", options->out_dir, "Output folder")->required();
  cmd->add_option("--seed", options->seed, "Corpus seed; the same seed gives byte-identical files")
      ->capture_default_str()
      ->check(unsigned_64());
  cmd->add_option("--singles", options->singles, "Single-person clips (HumanML3D format, 20 fps)")
      ->capture_default_str()->check(at_least(0));
  cmd->add_option("--pairs", options->pairs, "Two-person scenes (InterHuman format, 30 fps)")
      ->capture_default_str()->check(at_least(0));
  cmd->add_option("--groups", options->groups, "Group scenes of 3-10 people in the test split (the zero-shot evaluation)")
      ->capture_default_str()->check(at_least(0));
  cmd->add_option("--train-groups", options->train_groups,
                  "Further group scenes in the train split (S-Flow trains on them with several earlier people)")
      ->capture_default_str()->check(at_least(0));
  cmd->add_option("--threads", options->threads, "Worker threads")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->callback([options]() {
    CorpusOptions o = *options;
    auto bar = std::make_shared<ProgressBar>("synth");
    o.progress = [bar](const CorpusProgress& p) {
      double rate = p.elapsed_seconds > 0 ? p.done / p.elapsed_seconds : 0.0;
      bar->update(p.total > 0 ? static_cast<double>(p.done) / p.total : 1.0,
                  std::to_string(p.done) + "/" + std::to_string(p.total) + " clips, " +
                      std::to_string(static_cast<long>(rate)) + " clips/s");
    };
    CorpusStats stats = synthesize_corpus(o);
    bar->finish();
    std::printf("wrote %d single clips (%ld frames at 20 fps), %d pair scenes (%ld frames at 30 fps), %d + %d group scenes (test + train) to %s in %.1f s\n",
                stats.singles, stats.single_frames, stats.pairs, stats.pair_frames, stats.groups, stats.train_groups,
                o.out_dir.c_str(),
                stats.seconds);
    std::printf("actions:");
    for (const auto& [name, n] : stats.actions) std::printf(" %s=%d", name.c_str(), n);
    std::printf("\ninteractions:");
    for (const auto& [name, n] : stats.interactions) std::printf(" %s=%d", name.c_str(), n);
    std::printf("\ngroups:");
    for (const auto& [name, n] : stats.group_activities) std::printf(" %s=%d", name.c_str(), n);
    std::printf("\nstatistics in %s/stats.json\n", o.out_dir.c_str());
  });
}

}  // namespace umf::cli
