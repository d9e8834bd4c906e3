// `umf export`: a scene JSON (from `umf generate`) to BVH, FBX or glTF, on the
// SMPL-22 skeleton or retargeted onto the user's rig.
#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "export_flags.h"
#include "umf/error.h"
#include "umf/retarget/scene.h"

namespace umf::cli {

namespace {
struct ExportCommand {
  std::string scene;
  std::string out;
  std::string format;
  ExportOptions options;
};

void run_export(const ExportCommand& c) {
  std::string out = c.out;
  if (!c.format.empty()) {
    static const std::vector<std::string> formats = {"json", "bvh", "fbx", "gltf", "glb"};
    if (std::find(formats.begin(), formats.end(), c.format) == formats.end())
      throw InvalidArgument("--format must be json, bvh, fbx, gltf or glb, got '" + c.format + "'");
    // --format must agree with the extension, so nobody gets FBX bytes in a .bvh.
    ExportFormat wanted = export_format_for("x." + c.format);
    if (export_format_for(out) != wanted)
      throw InvalidArgument("--format " + c.format + " does not match the extension of --out '" + out + "'");
  }
  const ExportOptions options = checked_export_flags(out, c.options);
  Scene scene = read_scene_json(c.scene);
  for (const auto& f : export_scene(scene, out, options)) std::cerr << "wrote " << f << "\n";
}
}  // namespace

void add_export_command(CLI::App& app) {
  auto c = std::make_shared<ExportCommand>();
  CLI::App* cmd = app.add_subcommand("export", "Write a scene JSON as BVH, FBX or glTF, optionally on your own rig");
  cmd->add_option("--scene", c->scene, "Scene file written by `umf generate` (.json)")->required();
  cmd->add_option("--out", c->out, "Output file: .bvh (one per agent), .fbx, .gltf or .glb")->required();
  cmd->add_option("--format", c->format, "json, bvh, fbx, gltf or glb (default: from the extension of --out)");
  add_export_flags(cmd, c->options);
  cmd->callback([c]() { run_export(*c); });
}

}  // namespace umf::cli
