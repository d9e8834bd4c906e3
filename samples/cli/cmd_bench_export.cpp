// `umf bench-export`: the joints-to-files path on one core, timed. A real
// motion-capture clip (CMU 01_01 from assimp-testmodels, on the SMPL-22
// skeleton) is copied to N agents side by side; then rotation solving with
// foot locking, retargeting onto a rig, and BVH / FBX / GLB writing are each
// timed over several repeats. Figures (medians), not pass/fail.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench_stats.h"
#include "commands.h"
#include "umf/error.h"
#include "umf/retarget/bvh.h"
#include "umf/retarget/export.h"
#include "umf/retarget/fbx.h"
#include "umf/retarget/gltf.h"
#include "umf/retarget/rig_io.h"

namespace umf::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchExportOptions {
  int agents = 10;
  int frames = 300;
  int repeats = 5;
  std::string clip = "/usr/share/assimp/models/BVH/01_01.bvh";
  std::string rig;  // default: the clip's own CMU skeleton
  std::string out_dir;
};

template <class F>
double time_median(int repeats, F&& work) {
  std::vector<double> seconds;
  for (int i = 0; i < repeats; ++i) {
    auto start = Clock::now();
    work();
    seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  return 1e3 * median(seconds);
}

Scene bench_scene(const BenchExportOptions& o) {
  JointMotion clip = map_to_smpl22(read_bvh(o.clip));
  if (clip.num_frames() < 2) throw DataError(o.clip, "the clip has fewer than 2 frames");
  Scene scene;
  scene.fps = clip.fps;
  for (int a = 0; a < o.agents; ++a) {
    AgentMotion agent;
    agent.name = "agent_" + std::to_string(a + 1);
    agent.joints.fps = clip.fps;
    for (int t = 0; t < o.frames; ++t) {
      JointPositions p = clip.frames[t % clip.num_frames()];
      for (auto& j : p) j.x += 1.0f * a;  // side by side, one metre apart
      agent.joints.frames.push_back(p);
    }
    scene.agents.push_back(std::move(agent));
  }
  return scene;
}

void run_bench_export(const BenchExportOptions& o) {
  if (o.agents < 1 || o.frames < 2 || o.repeats < 1)
    throw InvalidArgument("--agents and --repeats must be at least 1 and --frames at least 2");
  Scene scene = bench_scene(o);
  fs::path dir = o.out_dir.empty() ? fs::temp_directory_path() / "umf-bench-export" : fs::path(o.out_dir);
  fs::create_directories(dir);

  ExportOptions smpl;
  std::vector<RigAnimation> solved;
  double solve_ms = time_median(o.repeats, [&] { solved = scene_animations(scene, smpl); });
  ExportOptions onto_rig;
  const std::string rig_path = o.rig.empty() ? o.clip : o.rig;
  onto_rig.rig_data = std::make_shared<const Rig>(read_rig(rig_path));  // read once, not timed
  std::vector<RigAnimation> retargeted;
  double retarget_ms = time_median(o.repeats, [&] { retargeted = scene_animations(scene, onto_rig); });
  double bvh_ms = time_median(o.repeats, [&] {
    for (const auto& a : retargeted) write_bvh((dir / (a.name + ".bvh")).string(), a);
  });
  double fbx_ms = time_median(o.repeats, [&] { write_fbx((dir / "scene.fbx").string(), retargeted); });
  double glb_ms = time_median(o.repeats, [&] { write_gltf((dir / "scene.glb").string(), retargeted); });

  std::printf("%d agents x %d frames (%s), one thread, median of %d\n", o.agents, o.frames, o.clip.c_str(), o.repeats);
  std::printf("  solve rotations + lock feet (SMPL-22)       %8.1f ms\n", solve_ms);
  std::printf("  solve + lock + retarget onto %-14s %8.1f ms  (%d bones)\n",
              fs::path(rig_path).filename().string().c_str(), retarget_ms, retargeted[0].rig.bone_count());
  std::printf("  write BVH (one file per agent)              %8.1f ms\n", bvh_ms);
  std::printf("  write FBX (binary 7.4, one file)            %8.1f ms\n", fbx_ms);
  std::printf("  write GLB (one file)                        %8.1f ms\n", glb_ms);
  std::printf("files in %s\n", dir.string().c_str());
}

}  // namespace

void add_bench_export_command(CLI::App& app) {
  auto o = std::make_shared<BenchExportOptions>();
  CLI::App* cmd = app.add_subcommand("bench-export", "Time solving, retargeting and BVH/FBX/GLB writing (figures)");
  cmd->add_option("--agents", o->agents, "Agents in the scene")->capture_default_str();
  cmd->add_option("--frames", o->frames, "Frames per agent")->capture_default_str();
  cmd->add_option("--repeats", o->repeats, "Repeats per measurement (the median is printed)")->capture_default_str();
  cmd->add_option("--clip", o->clip, "Source BVH clip")->capture_default_str();
  cmd->add_option("--rig", o->rig, "Rig to retarget onto (default: the clip's own skeleton)");
  cmd->add_option("--out-dir", o->out_dir, "Where the written files go (default: a temporary folder)");
  cmd->callback([o]() { run_bench_export(*o); });
}

}  // namespace umf::cli
