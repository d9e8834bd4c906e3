// umf.Scene: the generated scene as numpy arrays, and its JSON file form.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "umf/core/motion_quality.h"
#include "umf/error.h"
#include "umf/retarget/scene.h"
#include "umf/retarget/skeleton.h"

namespace umf::python {

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

std::vector<std::string> joint_names() {
  const auto& n = smpl_joint_names();
  return {n.begin(), n.end()};
}

std::vector<int> joint_parents() {
  const auto& p = smpl_parents();
  return {p.begin(), p.end()};
}

int num_frames(const Scene& s) { return s.num_frames(); }
int num_agents(const Scene& s) { return static_cast<int>(s.agents.size()); }

py::array_t<float> positions(const Scene& s) {
  py::array_t<float> out({num_agents(s), num_frames(s), kNumJoints, 3});
  auto r = out.mutable_unchecked<4>();
  for (int a = 0; a < num_agents(s); ++a)
    for (int t = 0; t < num_frames(s); ++t)
      for (int j = 0; j < kNumJoints; ++j)
        for (int k = 0; k < 3; ++k) r(a, t, j, k) = s.agents[a].joints.frames[t][j][k];
  return out;
}

// None unless every agent carries the optional per-frame data.
bool every_agent_has(const Scene& s, bool contacts) {
  if (s.agents.empty()) return false;
  for (const auto& a : s.agents)
    if ((contacts ? a.contacts.size() : a.rotations.size()) != static_cast<size_t>(s.num_frames())) return false;
  return true;
}

py::object contacts(const Scene& s) {
  if (!every_agent_has(s, true)) return py::none();
  py::array_t<float> out({num_agents(s), num_frames(s), 4});
  auto r = out.mutable_unchecked<3>();
  for (int a = 0; a < num_agents(s); ++a)
    for (int t = 0; t < num_frames(s); ++t)
      for (int k = 0; k < 4; ++k) r(a, t, k) = s.agents[a].contacts[t][k];
  return std::move(out);
}

py::object rotations_6d(const Scene& s) {
  if (!every_agent_has(s, false)) return py::none();
  py::array_t<float> out({num_agents(s), num_frames(s), kNumJoints, 6});
  auto r = out.mutable_unchecked<4>();
  for (int a = 0; a < num_agents(s); ++a)
    for (int t = 0; t < num_frames(s); ++t)
      for (int j = 0; j < kNumJoints; ++j) {
        const auto six = rotation_to_6d(s.agents[a].rotations[t][j]);
        for (int k = 0; k < 6; ++k) r(a, t, j, k) = six[k];
      }
  return std::move(out);
}

void require_shape(const py::buffer_info& b, const std::vector<py::ssize_t>& tail, const char* what) {
  bool ok = b.ndim == static_cast<py::ssize_t>(tail.size()) + 2;
  for (size_t i = 0; ok && i < tail.size(); ++i) ok = b.shape[i + 2] == tail[i];
  if (!ok) {
    std::string want = "[agents, frames";
    for (auto d : tail) want += ", " + std::to_string(d);
    throw InvalidArgument(std::string(what) + " must have shape " + want + "]");
  }
}

// A scene from arrays (tests, or motion made elsewhere); validated like a read file.
Scene make_scene(const FloatArray& positions, float fps, const std::optional<FloatArray>& contacts,
                 const std::optional<FloatArray>& rotations_6d, const std::string& prompt, uint64_t seed,
                 const std::optional<std::vector<std::string>>& names) {
  const auto p = positions.request();
  require_shape(p, {kNumJoints, 3}, "positions");
  const py::ssize_t agents = p.shape[0], frames = p.shape[1];
  if (agents < 1 || frames < 1) throw InvalidArgument("positions need at least one agent and one frame");
  if (names && static_cast<py::ssize_t>(names->size()) != agents)
    throw InvalidArgument("agent_names must have one name per agent");
  auto pr = positions.unchecked<4>();
  Scene s;
  s.fps = fps;
  s.prompt = prompt;
  s.seed = seed;
  for (py::ssize_t a = 0; a < agents; ++a) {
    AgentMotion agent;
    agent.name = names ? (*names)[a] : "agent_" + std::to_string(a + 1);
    agent.joints.fps = fps;
    agent.joints.frames.resize(frames);
    for (py::ssize_t t = 0; t < frames; ++t)
      for (int j = 0; j < kNumJoints; ++j) agent.joints.frames[t][j] = {pr(a, t, j, 0), pr(a, t, j, 1), pr(a, t, j, 2)};
    s.agents.push_back(std::move(agent));
  }
  if (contacts) {
    const auto c = contacts->request();
    require_shape(c, {4}, "contacts");
    if (c.shape[0] != agents || c.shape[1] != frames) throw InvalidArgument("contacts must match positions' agents and frames");
    auto cr = contacts->unchecked<3>();
    for (py::ssize_t a = 0; a < agents; ++a)
      for (py::ssize_t t = 0; t < frames; ++t)
        s.agents[a].contacts.push_back({cr(a, t, 0), cr(a, t, 1), cr(a, t, 2), cr(a, t, 3)});
  }
  if (rotations_6d) {
    const auto r = rotations_6d->request();
    require_shape(r, {kNumJoints, 6}, "rotations_6d");
    if (r.shape[0] != agents || r.shape[1] != frames)
      throw InvalidArgument("rotations_6d must match positions' agents and frames");
    auto rr = rotations_6d->unchecked<4>();
    for (py::ssize_t a = 0; a < agents; ++a)
      for (py::ssize_t t = 0; t < frames; ++t) {
        JointRotations q;
        for (int j = 0; j < kNumJoints; ++j) q[j] = rotation_from_6d(rr.data(a, t, j, 0));
        s.agents[a].rotations.push_back(q);
      }
  }
  validate_scene(s, "scene");
  return s;
}

// positions: [frames, 22, 3] -> the figures of umf/core/motion_quality.h as a dict.
py::dict motion_quality(const FloatArray& positions, float fps) {
  if (positions.ndim() != 3 || positions.shape(1) != kNumJoints || positions.shape(2) != 3)
    throw InvalidArgument("motion_quality: positions must have shape [frames, 22, 3]");
  JointMotion motion;
  motion.fps = fps;
  auto r = positions.unchecked<3>();
  motion.frames.resize(positions.shape(0));
  for (py::ssize_t t = 0; t < positions.shape(0); ++t)
    for (int j = 0; j < kNumJoints; ++j) motion.frames[t][j] = {r(t, j, 0), r(t, j, 1), r(t, j, 2)};
  const MotionQuality q = measure_motion_quality(motion);
  py::dict d;
  d["skating_ratio"] = q.skating_ratio;
  d["ankle_swing_m"] = q.ankle_swing_m;
  d["ankle_gap_m"] = q.ankle_gap_m;
  d["cadence_hz"] = q.cadence_hz;
  d["foot_lift_m"] = q.foot_lift_m;
  d["stance_foot_speed_m_s"] = q.stance_foot_speed_m_s;
  d["body_speed_m_s"] = q.body_speed_m_s;
  d["travel_m"] = q.travel_m;
  d["jerk_peak_ratio"] = q.jerk_peak_ratio;
  d["jerk_peak_frame"] = q.jerk_peak_frame;
  return d;
}

}  // namespace

void bind_scene(py::module_& m) {
  m.attr("JOINT_NAMES") = py::cast(joint_names());
  m.attr("PARENTS") = py::cast(joint_parents());

  py::class_<Scene>(m, "Scene", "N people's motion on the SMPL-22 skeleton: Y up, metres, one shared world frame.")
      .def(py::init(&make_scene), py::arg("positions"), py::arg("fps") = 20.0f, py::arg("contacts") = py::none(),
           py::arg("rotations_6d") = py::none(), py::arg("prompt") = "", py::arg("seed") = 0,
           py::arg("agent_names") = py::none(),
           "A scene from arrays: positions [A,T,22,3], contacts [A,T,4], rotations_6d [A,T,22,6] (float32).")
      .def_readonly("fps", &Scene::fps, "Frames per second.")
      .def_readonly("prompt", &Scene::prompt, "The prompt the scene was generated from.")
      .def_readonly("seed", &Scene::seed, "The random seed.")
      .def_readonly("model", &Scene::model, "The model file that generated it.")
      .def_readonly("unknown_words", &Scene::unknown_words, "Prompt words the model does not know.")
      .def_property_readonly("num_agents", &num_agents, "Number of people.")
      .def_property_readonly("num_frames", &num_frames, "Frames per person.")
      .def_property_readonly("agent_names",
                             [](const Scene& s) {
                               std::vector<std::string> n;
                               for (const auto& a : s.agents) n.push_back(a.name);
                               return n;
                             },
                             "Agent names (agent_1, ...), as armatures and files are named.")
      .def_property_readonly("positions", &positions, "Joint positions, float32 [agents, frames, 22, 3] (a copy).")
      .def_property_readonly("contacts", &contacts, "Foot contacts as 0/1, float32 [agents, frames, 4], or None.")
      .def_property_readonly("rotations_6d", &rotations_6d,
                             "Predicted local rotations (6D), float32 [agents, frames, 22, 6], or None.")
      .def_property_readonly("joint_names", [](const Scene&) { return joint_names(); }, "The 22 SMPL joint names.")
      .def_property_readonly("parents", [](const Scene&) { return joint_parents(); }, "Parent of each joint (-1: pelvis).")
      .def("to_json", [](const Scene& s) { return scene_to_json(s); }, "The scene's JSON text (the file format).")
      .def_static("from_json", [](const std::string& text) { return scene_from_json(text, "scene JSON"); },
                  "A scene from its JSON text.")
      .def("__repr__", [](const Scene& s) {
        return "<umf.Scene agents=" + std::to_string(s.agents.size()) + " frames=" + std::to_string(s.num_frames()) +
               " fps=" + std::to_string(s.fps) + ">";
      });

  m.def("motion_quality", &motion_quality,
        "How one person's motion looks, from joint positions alone (the same for real and generated): "
        "skating_ratio, ankle_swing_m, ankle_gap_m, cadence_hz, foot_lift_m, stance_foot_speed_m_s, "
        "body_speed_m_s, travel_m, jerk_peak_ratio, jerk_peak_frame.",
        py::arg("positions"), py::arg("fps"));
  m.def("read_scene_json", &read_scene_json, "Reads a scene file written by write_scene_json or `umf generate`.",
        py::arg("path"), py::call_guard<py::gil_scoped_release>());
  m.def("write_scene_json", [](const Scene& s, const std::string& path) { write_scene_json(path, s); },
        "Writes the scene file atomically (deterministic JSON).", py::arg("scene"),
        py::arg("path"), py::call_guard<py::gil_scoped_release>());
}

}  // namespace umf::python
