// Scene -> rig animations and files: the SMPL-22 skeleton or a user rig given
// as a file path or as rig JSON (what the Blender add-on reads off an armature).
#include <atomic>
#include <filesystem>
#include <fstream>
#include <optional>
#include <unistd.h>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "umf/error.h"
#include "umf/retarget/bone_map.h"
#include "umf/retarget/export.h"
#include "umf/retarget/retarget.h"
#include "umf/retarget/rig_io.h"

namespace umf::python {

namespace {

namespace fs = std::filesystem;

// The `rig` argument: None, a path, or a rig JSON dict parsed here.
struct RigArgument {
  std::string path;          // a rig file, or empty
  std::optional<Rig> given;  // a rig from JSON
};

RigArgument parse_rig(const py::object& rig) {
  RigArgument r;
  if (rig.is_none()) return r;
  if (py::isinstance<py::str>(rig) || py::hasattr(rig, "__fspath__")) {
    r.path = py::str(py::module_::import("os").attr("fspath")(rig)).cast<std::string>();
    if (r.path.empty()) throw InvalidArgument("rig path is empty");
    return r;
  }
  if (py::isinstance<py::dict>(rig)) {
    r.given = rig_from_json(to_json(rig), "rig JSON");
    return r;
  }
  throw InvalidArgument("rig must be None, a file path or a rig JSON dict");
}

// The `bone_map` argument: "auto", a preset name, a .json file, or a dict.
BoneMap resolve_bone_map(const Rig& rig, const py::object& bone_map, const std::string& source) {
  if (py::isinstance<py::dict>(bone_map)) return bone_map_from_json(to_json(bone_map), "bone map");
  const std::string name = bone_map.is_none() ? "auto" : py::str(bone_map).cast<std::string>();
  if (name.empty() || name == "auto") return detect_bone_map(rig, nullptr, source);
  if (fs::path(name).extension() == ".json") return bone_map_from_json(name);
  return match_bone_map_preset(rig, name);
}

// scene_animations for a rig held in memory (the core's takes a file path).
std::vector<RigAnimation> animations_on_rig(const Scene& scene, const Rig& rig, const BoneMap& map, bool in_place,
                                            bool feet, float smoothing) {
  validate_scene(scene, "scene");
  std::vector<RigAnimation> out;
  ExportOptions solve;
  solve.lock_feet = feet;
  solve.smoothing = smoothing;
  for (const auto& agent : scene.agents) {
    RotationMotion motion = export_motion(agent, solve);
    RetargetOptions r;
    r.in_place = in_place;
    r.name = agent.name;
    out.push_back(retarget(motion, rig, map, r));
  }
  return out;
}

bool is_auto(const py::object& bone_map) {
  return bone_map.is_none() || (py::isinstance<py::str>(bone_map) && (bone_map.cast<std::string>() == "auto" ||
                                                                       bone_map.cast<std::string>().empty()));
}

py::dict animation_dict(const RigAnimation& a) {
  const int B = a.rig.bone_count(), T = a.num_frames();
  py::array_t<float> rest_t({B, 3}), rest_r({B, 4}), root({T, 3}), rot({T, B, 4});
  auto rt = rest_t.mutable_unchecked<2>();
  auto rr = rest_r.mutable_unchecked<2>();
  for (int b = 0; b < B; ++b) {
    const glm::vec3& v = a.rig.rest_translations[b];
    const glm::quat& q = a.rig.rest_rotations[b];
    rt(b, 0) = v.x, rt(b, 1) = v.y, rt(b, 2) = v.z;
    rr(b, 0) = q.w, rr(b, 1) = q.x, rr(b, 2) = q.y, rr(b, 3) = q.z;
  }
  auto ro = root.mutable_unchecked<2>();
  auto q4 = rot.mutable_unchecked<3>();
  for (int t = 0; t < T; ++t) {
    ro(t, 0) = a.root_translations[t].x, ro(t, 1) = a.root_translations[t].y, ro(t, 2) = a.root_translations[t].z;
    for (int b = 0; b < B; ++b) {
      const glm::quat& q = a.rotations[t][b];
      q4(t, b, 0) = q.w, q4(t, b, 1) = q.x, q4(t, b, 2) = q.y, q4(t, b, 3) = q.z;
    }
  }
  py::dict d;
  d["name"] = a.name;
  d["fps"] = a.fps;
  d["bone_names"] = a.rig.bone_names;
  d["parents"] = a.rig.parents;
  d["rest_translations"] = rest_t;
  d["rest_rotations"] = rest_r;
  d["root_translations"] = root;
  d["rotations"] = rot;
  return d;
}

std::vector<RigAnimation> compute_animations(const Scene& scene, const py::object& rig, const py::object& bone_map,
                                             bool in_place, bool feet, float smoothing) {
  RigArgument r = parse_rig(rig);
  if (r.given) {
    BoneMap map = resolve_bone_map(*r.given, bone_map, "rig JSON");
    py::gil_scoped_release release;
    return animations_on_rig(scene, *r.given, map, in_place, feet, smoothing);
  }
  ExportOptions o;
  o.rig = r.path;
  o.in_place = in_place;
  o.lock_feet = feet;
  o.smoothing = smoothing;
  if (!r.path.empty() && !is_auto(bone_map)) {
    if (py::isinstance<py::dict>(bone_map)) {
      // The core takes a map file; a dict is resolved here against the read rig.
      Rig file_rig = read_rig(r.path);
      BoneMap map = resolve_bone_map(file_rig, bone_map, r.path);
      py::gil_scoped_release release;
      return animations_on_rig(scene, file_rig, map, in_place, feet, smoothing);
    }
    o.bone_map = py::str(bone_map).cast<std::string>();
  }
  py::gil_scoped_release release;
  return scene_animations(scene, o);
}

py::list rig_animations(const Scene& scene, const py::object& rig, const py::object& bone_map, bool in_place,
                        bool feet, float smoothing) {
  py::list out;
  for (const auto& a : compute_animations(scene, rig, bone_map, in_place, feet, smoothing)) out.append(animation_dict(a));
  return out;
}

// A temporary JSON file (rig or bone map) for the core's file-based export path.
struct TemporaryJsonFile {
  std::string path;
  explicit TemporaryJsonFile(const nlohmann::json& json) {
    static std::atomic<int> counter{0};
    path = (fs::temp_directory_path() / ("umf-rig-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) +
                                         ".json")).string();
    std::ofstream(path) << json.dump();
  }
  ~TemporaryJsonFile() {
    std::error_code ignored;
    fs::remove(path, ignored);
  }
};

std::vector<std::string> export_scene_py(const Scene& scene, const py::object& path_object, const py::object& rig,
                                         const py::object& bone_map, bool in_place, bool feet, bool z_up,
                                         float smoothing) {
  const std::string path = py::str(py::module_::import("os").attr("fspath")(path_object)).cast<std::string>();
  RigArgument r = parse_rig(rig);
  ExportOptions o;
  o.in_place = in_place;
  o.lock_feet = feet;
  o.z_up = z_up;
  o.smoothing = smoothing;
  std::optional<TemporaryJsonFile> temporary;
  if (r.given) {
    resolve_bone_map(*r.given, bone_map, "rig JSON");  // errors name the rig JSON, not the temporary file
    temporary.emplace(rig_to_json(*r.given));
    o.rig = temporary->path;
  } else {
    o.rig = r.path;
  }
  std::optional<TemporaryJsonFile> map_file;
  if (!o.rig.empty() && !is_auto(bone_map)) {
    if (py::isinstance<py::dict>(bone_map)) {
      map_file.emplace(bone_map_to_json(bone_map_from_json(to_json(bone_map), "bone map")));
      o.bone_map = map_file->path;
    } else {
      o.bone_map = py::str(bone_map).cast<std::string>();
    }
  }
  py::gil_scoped_release release;
  return export_scene(scene, path, o);
}

}  // namespace

void bind_rig(py::module_& m) {
  m.def("rig_animations", &rig_animations,
        "Per agent a dict: name, fps, bone_names, parents, rest_translations [B,3], rest_rotations [B,4] (w,x,y,z),\n"
        "root_translations [T,3], rotations [T,B,4] (w,x,y,z; local, rest included). rig: None (SMPL-22), a rig\n"
        "file path or a rig JSON dict; bone_map: 'auto', a preset, a .json map file or a dict. Y up, metres.\n"
        "smoothing: the rotation solver's zero-phase Gaussian in frames (0: none). Agents whose rotations already\n"
        "reproduce their joints (generated scenes) are taken as they are; smoothing and lock_feet then do nothing.",
        py::arg("scene"), py::arg("rig") = py::none(), py::arg("bone_map") = "auto",
        py::arg("in_place") = false, py::arg("lock_feet") = true, py::arg("smoothing") = 0.5f);
  m.def("export_scene", &export_scene_py,
        "Writes the scene as .json, .bvh (one file per agent when several), .fbx, .gltf or .glb; returns the files.",
        py::arg("scene"), py::arg("path"), py::arg("rig") = py::none(),
        py::arg("bone_map") = "auto", py::arg("in_place") = false, py::arg("lock_feet") = true,
        py::arg("z_up") = false, py::arg("smoothing") = 0.5f);
  m.def("read_rig", [](const std::string& path) { return from_json(rig_to_json(read_rig(path))); },
        "A rig file (.bvh, .fbx, .gltf, .glb, .dae, .json) as a rig JSON dict (metres, Y up).", py::arg("path"));
  m.def("validate_rig_json", [](const py::dict& rig) { return from_json(rig_to_json(rig_from_json(to_json(rig), "rig JSON"))); },
        "Checks a rig JSON dict and returns it normalised (parents first); raises DataError.", py::arg("rig"));
  m.def("detect_bone_map", [](const py::object& rig) {
          // Unlike rig_animations, there is no SMPL skeleton to fall back on.
          if (rig.is_none()) throw InvalidArgument("detect_bone_map needs a rig: a file path or a rig JSON dict");
          RigArgument r = parse_rig(rig);
          Rig loaded = r.given ? *r.given : read_rig(r.path);
          std::string preset;
          BoneMap map = detect_bone_map(loaded, &preset, r.given ? "rig JSON" : r.path);
          return py::make_tuple(preset, from_json(bone_map_to_json(map)));
        }, "(preset name or 'topology', {smpl joint: rig bone}) for a rig path or rig JSON dict.", py::arg("rig"));
  m.def("bone_map_presets", &bone_map_preset_names, "Names of the bone-map presets.");
}

}  // namespace umf::python
