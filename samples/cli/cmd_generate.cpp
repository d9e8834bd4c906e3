// `umf generate`: prompt + number of people in, a scene file out.
#include <filesystem>
#include <iostream>
#include <sstream>

#include <unistd.h>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "export_flags.h"
#include "precision_option.h"
#include "progress_bar.h"
#include "umf/generator.h"
#include "number_checks.h"

namespace umf::cli {
namespace {

struct GenerateOptions {
  GenerateParams params = default_generate_params();
  std::string out;
  std::string model;
  std::string pflow_steps;
  bool pflow_steps_given = false;  // so that an empty --pflow-steps "" is refused, not the default
  std::string precision = "fp32";
  ExportOptions export_options;
  bool quiet = false;
};

// Fails before any work when the output cannot be written.
void require_writable_output(const std::string& out) {
  namespace fs = std::filesystem;
  fs::path p(out);
  export_format_for(out);  // a known extension, before any work
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir)) throw DataError(out, "output folder does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw DataError(out, "output folder is not writable");
}

void run_generate(GenerateOptions& o) {
  require_writable_output(o.out);
  if (!o.export_options.rig.empty() && !std::filesystem::is_regular_file(o.export_options.rig))
    throw DataError(o.export_options.rig, "no such rig file");
  o.export_options = checked_export_flags(o.out, o.export_options);
  if (o.pflow_steps_given)
    std::tie(o.params.pflow_low_steps, o.params.pflow_high_steps) = parse_step_pair("--pflow-steps", o.pflow_steps);
  o.params.bf16 = o.precision == "bf16";
  std::string model_path = o.model.empty() ? default_model_path() : o.model;
  auto generator = Generator::load(model_path);
  ProgressBar bar("generate", o.quiet);
  o.params.progress = [&](float fraction, const std::string& stage) { bar.update(fraction, stage); };
  Scene scene = generator->generate(o.params);
  bar.finish();
  std::vector<std::string> written = export_scene(scene, o.out, o.export_options);
  if (!scene.unknown_words.empty()) {
    std::cerr << "umf: note: words the model does not know:";
    for (const auto& w : scene.unknown_words) std::cerr << " " << w;
    std::cerr << "\n";
  }
  if (!o.quiet)
    for (const auto& f : written)
      std::cerr << "wrote " << f << ": " << scene.agents.size() << (scene.agents.size() == 1 ? " agent, " : " agents, ")
                << scene.num_frames() << " frames at "
                << scene.fps << " fps\n";
}

}  // namespace

void add_generate_command(CLI::App& app) {
  auto o = std::make_shared<GenerateOptions>();
  CLI::App* cmd = app.add_subcommand("generate", "Generate motion for N people from a text prompt");
  cmd->add_option("--prompt", o->params.prompt, "What the people do")->required();
  cmd->add_option("--agents", o->params.agents, "Number of people")->capture_default_str();
  cmd->add_option("--seconds", o->params.seconds, "Duration in seconds")->capture_default_str();
  cmd->add_option("--seed", o->params.seed, "Random seed (same seed, same bytes)")
      ->capture_default_str()
      ->check(unsigned_64());
  cmd->add_option("--out", o->out, "Output file: .json (the scene), .bvh (one per agent), .fbx, .gltf or .glb")->required();
  cmd->add_option("--model", o->model, "Model file (default: $UMF_MODEL or the embedded default)");
  cmd->add_option_function<std::string>(
      "--pflow-steps",
      [o](const std::string& text) {
        o->pflow_steps = text;
        o->pflow_steps_given = true;
      },
      "P-Flow steps LOW,HIGH (default 45,5)");
  cmd->add_option("--sflow-steps", o->params.sflow_steps, "S-Flow steps per further person")->capture_default_str();
  cmd->add_option("--guidance", o->params.guidance, "Classifier-free guidance scale of P-Flow (the first person)")
      ->capture_default_str();
  cmd->add_option("--sflow-guidance", o->params.sflow_guidance,
                  "Classifier-free guidance scale of S-Flow (every further person)")->capture_default_str();
  cmd->add_option("--sflow-guided-until", o->params.sflow_guided_until,
                  "S-Flow evaluates both guidance branches before this time of its path, in (0, 1], and reuses their "
                  "last difference after it (1: at every step, slower)")->capture_default_str();
  cmd->add_flag("--rk4", o->params.use_rk4, "Integrate with RK4 instead of Euler");
  add_precision_option(cmd, o->precision, "fp32, or bf16: matrix products in bfloat16 (faster with avx512_bf16)");
  cmd->add_flag("!--no-keep-apart", o->params.keep_apart,
                "Keep the model's placement even where people overlap (default: shift them apart)");
  cmd->add_flag("!--no-solve", o->params.solve_skeleton,
                "Write the decoder's joints as they are (default: solved onto a bone-length-true skeleton, feet planted)");
  cmd->add_option("--threads", o->params.threads, "CPU threads (0: all cores)")->capture_default_str()->check(CLI::Range(0, 256));
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  add_export_flags(cmd, o->export_options);
  cmd->callback([o]() { run_generate(*o); });
}

}  // namespace umf::cli
