// `umf model info|compact|vae-check`: what a model file holds, a half-precision copy
// for shipping (the embedded default is stored that way), and how well its VAE reconstructs real clips.
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "umf/eval/evaluator.h"
#include "umf/model/model_file.h"
#include "umf/model/vae_check.h"
#include "number_checks.h"

namespace umf::cli {

namespace {
nlohmann::json quality_json(const MotionQuality& q) {
  return {{"skating_ratio", q.skating_ratio},        {"ankle_swing_m", q.ankle_swing_m},
          {"ankle_gap_m", q.ankle_gap_m},            {"cadence_hz", q.cadence_hz},
          {"foot_lift_m", q.foot_lift_m},            {"stance_foot_speed_m_s", q.stance_foot_speed_m_s},
          {"body_speed_m_s", q.body_speed_m_s},      {"jerk_peak_ratio", q.jerk_peak_ratio}};
}
}  // namespace

void add_model_commands(CLI::App& app) {
  CLI::App* model = app.add_subcommand("model", "Inspect or convert model files");
  model->require_subcommand(1);

  auto info_path = std::make_shared<std::string>();
  CLI::App* info = model->add_subcommand("info", "Print a model file's configuration and training record");
  info->add_option("model", *info_path, "Model file")->required();
  info->callback([info_path]() {
    LoadedModel m = load_model(*info_path);
    int64_t params = 0;
    for (const auto& p : m.model->parameters()) params += p.numel();
    nlohmann::json out = {{"file", *info_path},
                          {"parameters", params},
                          {"trained", m.metadata.trained},
                          {"vocabulary_ids", m.metadata.vocabulary.size()},
                          {"config", m.metadata.config},
                          {"training", m.metadata.training}};
    out["training"].erase("latents");
    std::cout << out.dump(2) << "\n";
  });

  auto vae = std::make_shared<std::pair<std::string, VaeCheckOptions>>();
  CLI::App* recon = model->add_subcommand("vae-check", "Measure the VAE's reconstruction of real clips in metres, and whether raised hands, jumps, steps and hand contacts survive it");
  recon->add_option("model", vae->first, "Model file")->required();
  recon->add_option("--data", vae->second.data, "HumanML3D- or InterHuman-layout folder")->required();
  recon->add_option("--split", vae->second.split, "Split to read")->capture_default_str();
  recon->add_option("--max-clips", vae->second.max_clips, "Clips to measure")->capture_default_str();
  recon->add_option("--threads", vae->second.threads, "CPU threads (0: torch's default)")->capture_default_str()->check(CLI::Range(0, 256));
  recon->callback([vae]() {
    VaeCheckReport r = check_vae(vae->first, vae->second);
    nlohmann::json out = {{"clips", r.clips},
                          {"joint_error_m", r.joint_error_m},
                          {"root_relative_error_m", r.root_relative_error_m},
                          {"root_error_m", r.root_error_m},
                          {"bone_length_error_m", r.bone_length_error_m},
                          {"mean_pose_baseline_m", r.mean_pose_error_m},
                          {"swapped_latent_error_m", r.swapped_latent_error_m},
                          {"raised_hand_clips", r.raised_hand_clips},
                          {"raised_hand_kept", r.raised_hand_kept},
                          {"pelvis_rise_clips", r.pelvis_rise_clips},
                          {"pelvis_rise_kept", r.pelvis_rise_kept},
                          {"pelvis_rise_real_m", r.pelvis_rise_real_m},
                          {"pelvis_rise_decoded_m", r.pelvis_rise_decoded_m},
                          {"walking_clips", r.walking_clips},
                          {"ankle_lift_real_m", r.ankle_lift_real_m},
                          {"ankle_lift_decoded_m", r.ankle_lift_decoded_m},
                          {"walking_real", quality_json(r.walking_real)},
                          {"walking_decoded", quality_json(r.walking_decoded)},
                          {"walking_decoded_noisy_latent", quality_json(r.walking_decoded_noisy)},
                          {"foot_contact_real", r.foot_contact_real},
                          {"foot_contact_decoded", r.foot_contact_decoded},
                          {"pair_clips", r.pair_clips},
                          {"pelvis_distance_error_m", r.pelvis_distance_error_m},
                          {"hand_contact_clips", r.hand_contact_clips},
                          {"hand_contact_kept", r.hand_contact_kept},
                          {"hand_contact_real_m", r.hand_contact_real_m},
                          {"hand_contact_decoded_m", r.hand_contact_decoded_m},
                          {"hand_contact_wrist_pose_error_m", r.hand_contact_wrist_pose_error_m},
                          {"hand_contact_pelvis_error_m", r.hand_contact_pelvis_error_m},
                          {"hand_contact_pelvises_real_m", r.hand_contact_pelvises_real_m},
                          {"hand_contact_pelvises_decoded_m", r.hand_contact_pelvises_decoded_m}};
    std::cout << out.dump(2) << "\n";
  });

  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  CLI::App* compact = model->add_subcommand("compact", "Write a copy with half-precision weights");
  compact->add_option("--in", *in, "Model file to read")->required();
  compact->add_option("--out", *out, "Model file to write")->required();
  compact->callback([in, out]() {
    LoadedModel m = load_model(*in);
    save_model(*out, m.model, m.metadata, WeightPrecision::kFloat16);
    std::cout << "wrote " << *out << "\n";
  });

  auto legacy = std::make_shared<std::pair<std::string, std::string>>();
  auto trusted = std::make_shared<bool>(false);
  CLI::App* convert = model->add_subcommand(
      "convert", "Rewrite an old (version 1-2) model or evaluator file, a TorchScript archive, in the current format; "
                 "reading the archive runs the code it carries, so --trusted is required");
  convert->add_option("--in", legacy->first, "Old model (.umf) or evaluator (.umfe) file")->required();
  convert->add_option("--out", legacy->second, "File to write")->required();
  convert->add_flag("--trusted", *trusted, "Confirm that the old file comes from a source you trust");
  convert->callback([legacy, trusted]() {
    if (!*trusted)
      throw InvalidArgument("umf model convert: an old model file can run code when it is read; pass --trusted if you "
                            "trust where " + legacy->first + " came from");
    if (legacy->first.size() > 5 && legacy->first.substr(legacy->first.size() - 5) == ".umfe") convert_legacy_evaluator(legacy->first, legacy->second);
    else convert_legacy_model(legacy->first, legacy->second);
    std::cout << "wrote " << legacy->second << "\n";
  });
}

}  // namespace umf::cli
