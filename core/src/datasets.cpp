#include "umf/core/datasets.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "umf/core/error.h"
#include "umf/core/features.h"
#include "umf/core/motion_ops.h"

namespace umf {
namespace fs = std::filesystem;

namespace {

constexpr float kHumanML3DFps = 20.0f;
constexpr float kInterHumanFps = 30.0f;

std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

std::string join(const fs::path& a, const std::string& b) { return (a / b).string(); }

std::vector<std::string> read_lines(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw DataError(path, "cannot open " + what + " (missing or unreadable)");
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  if (in.bad()) throw DataError(path, "read error in " + what);
  return lines;
}

std::string shape_text(const FloatArray& a) {
  std::string s;
  for (size_t i = 0; i < a.shape.size(); ++i) s += (i ? " x " : "") + std::to_string(a.shape[i]);
  return s.empty() ? "a scalar" : s;
}

void require_finite(const FloatArray& a, const std::string& path) {
  for (size_t i = 0; i < a.data.size(); ++i)
    if (!std::isfinite(a.data[i])) {
      int64_t row = a.row_size() > 0 ? static_cast<int64_t>(i) / a.row_size() : 0;
      throw DataError(path, "contains NaN or Inf (first at frame " + std::to_string(row) + ")");
    }
}

// A start/end field of a caption line. HumanML3D's own loader reads "nan" as
// 0 (whole clip), so real files with it are accepted the same way.
float parse_seconds(const std::string& field, const std::string& path, int line_no, const char* which) {
  std::string s = trim(field);
  std::string lower = s;
  for (auto& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "nan") return 0.0f;
  const std::string where = "line " + std::to_string(line_no) + ": ";
  if (s.empty()) throw DataError(path, where + std::string(which) + " time is empty");
  char* end = nullptr;
  errno = 0;
  float v = std::strtof(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v))
    throw DataError(path, where + std::string(which) + " time '" + s + "' is not a number");
  if (v < 0.0f) throw DataError(path, where + std::string(which) + " time '" + s + "' is negative");
  return v;
}

// "2.5" stays "2.5", "0" becomes "0.0", as HumanML3D writes times.
std::string seconds_text(float v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", static_cast<double>(v));
  std::string s = buf;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

// Split files of a data set: the named one, or the union of all for "all".
std::vector<std::string> split_ids(const fs::path& folder, const std::string& split) {
  if (split != "all") return read_split(join(folder, split + ".txt"));
  std::vector<std::string> ids;
  std::set<std::string> seen;
  bool any = false;
  for (const char* name : {"train", "val", "test"}) {
    std::string p = join(folder, std::string(name) + ".txt");
    if (!fs::exists(p)) continue;
    any = true;
    for (auto& id : read_split(p))
      if (seen.insert(id).second) ids.push_back(id);
  }
  if (!any) throw DataError(folder.string(), "no split file (train.txt, val.txt, test.txt) found");
  return ids;
}

FloatArray read_array(const std::string& path, const std::string& listed_in) {
  if (!fs::exists(path)) throw DataError(path, "motion file is missing (the ID is listed in " + listed_in + ")");
  FloatArray a = read_npy(path);
  require_finite(a, path);
  return a;
}

JointMotion joints_from_array(const FloatArray& a, float fps) {
  JointMotion m;
  m.fps = fps;
  m.frames.resize(static_cast<size_t>(a.rows()));
  for (int64_t t = 0; t < a.rows(); ++t) {
    const float* r = a.row(t);
    for (int j = 0; j < kNumJoints; ++j) m.frames[t][j] = {r[3 * j], r[3 * j + 1], r[3 * j + 2]};
  }
  return m;
}

JointMotion slice(const JointMotion& m, int begin, int end) {
  JointMotion out;
  out.fps = m.fps;
  out.frames.assign(m.frames.begin() + begin, m.frames.begin() + end);
  return out;
}

// Frames kept for a clip of n frames: 0 if shorter than min_seconds, at most
// max_seconds worth otherwise. The duration of n frames is n / fps.
int kept_frames(int n, float fps, const LoadOptions& o) {
  if (n < o.min_seconds * fps - 1e-4f) return 0;
  double limit = std::floor(static_cast<double>(o.max_seconds) * fps + 1e-4);
  return limit >= n ? n : std::max(0, static_cast<int>(limit));
}

void report(const LoadOptions& o, int done, int total) {
  if (o.progress) o.progress(done, total);
}

}  // namespace

std::vector<std::string> read_split(const std::string& path) {
  std::vector<std::string> ids;
  for (const auto& line : read_lines(path, "split file")) {
    std::string id = trim(line);
    if (!id.empty()) ids.push_back(id);
  }
  return ids;
}

std::vector<Caption> read_humanml3d_captions(const std::string& path) {
  std::vector<Caption> out;
  auto lines = read_lines(path, "caption file");
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string line = trim(lines[i]);
    if (line.empty()) continue;
    const int line_no = static_cast<int>(i) + 1;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    // The caption itself comes first; the last three '#' fields are fixed.
    size_t h3 = line.rfind('#');
    size_t h2 = h3 == std::string::npos || h3 == 0 ? std::string::npos : line.rfind('#', h3 - 1);
    size_t h1 = h2 == std::string::npos || h2 == 0 ? std::string::npos : line.rfind('#', h2 - 1);
    if (h1 == std::string::npos)
      throw DataError(path, where + "expected 'caption#word/POS ...#start#end', found '" + line + "'");
    Caption c;
    c.text = trim(line.substr(0, h1));
    if (c.text.empty()) throw DataError(path, where + "caption text is empty");
    std::istringstream tokens(line.substr(h1 + 1, h2 - h1 - 1));
    std::string tok;
    while (tokens >> tok) {
      if (tok.find('/') == std::string::npos || tok.front() == '/' || tok.back() == '/')
        throw DataError(path, where + "token '" + tok + "' is not of the form word/POS");
      c.tokens.push_back(tok);
    }
    c.start = parse_seconds(line.substr(h2 + 1, h3 - h2 - 1), path, line_no, "start");
    c.end = parse_seconds(line.substr(h3 + 1), path, line_no, "end");
    if (c.end != 0.0f && c.end <= c.start)
      throw DataError(path, where + "end time " + seconds_text(c.end) + " is not after start time " +
                                seconds_text(c.start));
    out.push_back(std::move(c));
  }
  if (out.empty()) throw DataError(path, "caption file is empty");
  return out;
}

std::vector<MotionClip> load_humanml3d(const std::string& root_text, const LoadOptions& options) {
  const fs::path root(root_text);
  if (!(options.fps > 0.0f)) throw InvalidArgument("load_humanml3d: fps must be positive");
  const std::string split_name = options.split == "all" ? "the split files" : options.split + ".txt";
  std::vector<std::string> ids = split_ids(root, options.split);
  std::vector<MotionClip> clips;
  const int total = static_cast<int>(ids.size());
  for (int k = 0; k < total; ++k) {
    if (options.max_clips >= 0 && static_cast<int>(clips.size()) >= options.max_clips) break;
    const std::string& id = ids[k];
    const bool mirrored = !id.empty() && id[0] == 'M';
    if (mirrored && !options.include_mirrored) {
      report(options, k + 1, total);
      continue;
    }
    const std::string joints_path = join(root / "new_joints", id + ".npy");
    FloatArray joints = read_array(joints_path, split_name);
    if (joints.shape.size() != 3 || joints.shape[1] != kNumJoints || joints.shape[2] != 3)
      throw DataError(joints_path, "expected shape T x 22 x 3, found " + shape_text(joints));
    if (joints.rows() < 2) throw DataError(joints_path, "motion has fewer than 2 frames");
    const int T = static_cast<int>(joints.rows());

    const std::string vecs_path = join(root / "new_joint_vecs", id + ".npy");
    if (fs::exists(vecs_path)) {
      FloatArray vecs = read_npy(vecs_path);
      if (vecs.shape.size() != 2 || vecs.shape[1] != kHumanML3DFeatureDim ||
          (vecs.rows() != T - 1 && vecs.rows() != T))
        throw DataError(vecs_path, "expected shape " + std::to_string(T - 1) + " x 263 (T-1 rows for the " +
                                       std::to_string(T) + "-frame new_joints file), found " + shape_text(vecs));
      require_finite(vecs, vecs_path);
    }

    const std::string text_path = join(root / "texts", id + ".txt");
    if (!fs::exists(text_path)) throw DataError(text_path, "caption file is missing for motion " + id);
    std::vector<Caption> captions = read_humanml3d_captions(text_path);

    // Whole-clip captions share one clip; each distinct segment is its own clip.
    std::map<std::pair<float, float>, std::vector<Caption>> groups;
    for (auto& c : captions) groups[{c.start, c.end}].push_back(c);

    JointMotion full = joints_from_array(joints, kHumanML3DFps);
    const float duration = T / kHumanML3DFps;
    for (auto& [span, caps] : groups) {
      const bool whole = span.first == 0.0f && span.second == 0.0f;
      int begin = 0, end = T;
      std::string clip_id = id;
      if (!whole) {
        if (span.first >= duration)
          throw DataError(text_path, "caption segment " + seconds_text(span.first) + "-" + seconds_text(span.second) +
                                         " s starts after the end of the " + seconds_text(duration) + " s motion");
        begin = static_cast<int>(std::floor(span.first * kHumanML3DFps));
        end = span.second == 0.0f ? T : std::min(T, static_cast<int>(std::floor(span.second * kHumanML3DFps)));
        clip_id = id + "@" + seconds_text(span.first) + "-" + seconds_text(span.second);
      }
      int n = kept_frames(end - begin, kHumanML3DFps, options);
      if (n < 2) continue;
      JointMotion part = slice(full, begin, begin + n);
      if (options.fps != kHumanML3DFps) part = resample_keeping_bones(part, options.fps);
      if (part.num_frames() < 2) continue;
      MotionClip clip;
      clip.id = clip_id;
      clip.source = "humanml3d";
      clip.fps = options.fps;
      clip.mirrored = mirrored;
      clip.people.push_back(features_from_positions(part));
      clip.captions = caps;
      clips.push_back(std::move(clip));
      if (options.max_clips >= 0 && static_cast<int>(clips.size()) >= options.max_clips) break;
    }
    report(options, k + 1, total);
  }
  return clips;
}

std::vector<MotionClip> load_interhuman(const std::string& root_text, const LoadOptions& options) {
  const fs::path root(root_text);
  if (!(options.fps > 0.0f)) throw InvalidArgument("load_interhuman: fps must be positive");
  const fs::path split_dir = root / "split";
  const std::string split_name = options.split == "all" ? "split/*.txt" : "split/" + options.split + ".txt";
  std::vector<std::string> ids = split_ids(split_dir, options.split);
  std::set<std::string> ignored;
  const std::string ignore_path = join(split_dir, "ignore_list.txt");
  if (fs::exists(ignore_path))
    for (auto& id : read_split(ignore_path)) ignored.insert(id);

  // person1, person2, ... folders in numeric order.
  std::vector<std::pair<int, fs::path>> person_dirs;
  const fs::path motions = root / "motions_processed";
  if (!fs::is_directory(motions)) throw DataError(motions.string(), "folder is missing");
  for (const auto& e : fs::directory_iterator(motions)) {
    std::string name = e.path().filename().string();
    if (!e.is_directory() || name.rfind("person", 0) != 0 || name.size() == 6) continue;
    if (!std::all_of(name.begin() + 6, name.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      continue;
    person_dirs.push_back({std::stoi(name.substr(6)), e.path()});
  }
  std::sort(person_dirs.begin(), person_dirs.end());
  if (person_dirs.empty() || person_dirs[0].first != 1)
    throw DataError(motions.string(), "has no person1 folder");

  std::vector<MotionClip> clips;
  const int total = static_cast<int>(ids.size());
  for (int k = 0; k < total; ++k) {
    if (options.max_clips >= 0 && static_cast<int>(clips.size()) >= options.max_clips) break;
    const std::string& id = ids[k];
    if (ignored.count(id)) {
      report(options, k + 1, total);
      continue;
    }
    std::vector<FloatArray> people;
    std::string first_path;
    for (const auto& [number, dir] : person_dirs) {
      const std::string path = join(dir, id + ".npy");
      if (number != 1 && !fs::exists(path)) continue;
      FloatArray f = read_array(path, split_name);
      if (f.shape.size() != 2 || f.shape[1] != kFeatureDim)
        throw DataError(path, "expected shape T x 262, found " + shape_text(f));
      if (f.rows() < 2) throw DataError(path, "motion has fewer than 2 frames");
      if (!people.empty() && f.rows() != people[0].rows())
        throw DataError(path, "has " + std::to_string(f.rows()) + " frames but " + first_path + " has " +
                                  std::to_string(people[0].rows()) + " (all persons must have the same length)");
      if (people.empty()) first_path = path;
      people.push_back(std::move(f));
    }

    const std::string annot_path = join(root / "annots", id + ".txt");
    if (!fs::exists(annot_path)) throw DataError(annot_path, "description file is missing for scene " + id);
    std::vector<Caption> captions;
    for (const auto& line : read_lines(annot_path, "description file")) {
      std::string text = trim(line);
      if (text.empty()) continue;
      Caption c;
      c.text = text;
      c.tokens = tag_caption(text);
      captions.push_back(std::move(c));
    }
    if (captions.empty()) throw DataError(annot_path, "description file is empty");

    const int T = static_cast<int>(people[0].rows());
    const int n = kept_frames(T, kInterHumanFps, options);
    if (n < 2) {
      report(options, k + 1, total);
      continue;
    }
    MotionClip clip;
    clip.id = id;
    clip.source = "interhuman";
    clip.fps = options.fps;
    clip.captions = std::move(captions);
    for (auto& f : people) {
      f.shape[0] = n;
      f.data.resize(static_cast<size_t>(n) * kFeatureDim);
      if (options.fps != kInterHumanFps) {
        // Velocities and contacts are per-frame quantities and 6D rotations do
        // not interpolate linearly, so rows cannot simply be blended: the
        // positions are resampled and every feature recomputed from them.
        JointMotion m = resample_keeping_bones(positions_from_features(f, kInterHumanFps), options.fps);
        if (m.num_frames() < 2) break;
        f = features_from_positions(m);
      }
      clip.people.push_back(std::move(f));
    }
    if (clip.people.size() == people.size()) clips.push_back(std::move(clip));
    report(options, k + 1, total);
  }
  return clips;
}

float native_fps(const std::string& root) {
  if (fs::is_directory(fs::path(root) / "new_joints")) return 20.0f;
  if (fs::is_directory(fs::path(root) / "motions_processed")) return 30.0f;
  throw DataError(root, "not a data set folder: expected new_joints/ (HumanML3D) or motions_processed/ (InterHuman)");
}

std::vector<MotionClip> load_dataset(const std::string& root, const LoadOptions& options) {
  if (fs::is_directory(fs::path(root) / "new_joints")) return load_humanml3d(root, options);
  if (fs::is_directory(fs::path(root) / "motions_processed")) return load_interhuman(root, options);
  if (!fs::exists(root)) throw DataError(root, "data set folder does not exist");
  throw DataError(root, "not a data set folder: expected new_joints/ (HumanML3D) or motions_processed/ (InterHuman)");
}

void write_humanml3d_clip(const std::string& root_text, const std::string& id, const JointMotion& motion_in,
                          const std::vector<Caption>& captions) {
  const fs::path root(root_text);
  if (id.empty() || id.find_first_of("/\\") != std::string::npos)
    throw InvalidArgument("write_humanml3d_clip: bad clip id '" + id + "'");
  if (captions.empty()) throw InvalidArgument("write_humanml3d_clip: clip " + id + " has no caption");
  JointMotion motion = motion_in.fps == kHumanML3DFps ? motion_in : resample_keeping_bones(motion_in, kHumanML3DFps);
  if (motion.num_frames() < 2) throw InvalidArgument("write_humanml3d_clip: clip " + id + " has fewer than 2 frames");
  for (const auto& f : motion.frames)
    for (const auto& p : f)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw InvalidArgument("write_humanml3d_clip: clip " + id + " has NaN or Inf positions");

  std::string text;
  for (const auto& c : captions) {
    if (c.text.find_first_of("#\n\r") != std::string::npos)
      throw InvalidArgument("write_humanml3d_clip: caption of " + id + " contains '#' or a line break");
    std::vector<std::string> tokens = c.tokens.empty() ? tag_caption(c.text) : c.tokens;
    std::string joined;
    for (size_t i = 0; i < tokens.size(); ++i) joined += (i ? " " : "") + tokens[i];
    text += c.text + "#" + joined + "#" + seconds_text(c.start) + "#" + seconds_text(c.end) + "\n";
  }

  FloatArray joints;
  joints.shape = {motion.num_frames(), kNumJoints, 3};
  joints.data.reserve(joints.shape[0] * kNumJoints * 3);
  for (const auto& f : motion.frames)
    for (const auto& p : f) joints.data.insert(joints.data.end(), {p.x, p.y, p.z});

  for (const char* sub : {"new_joints", "new_joint_vecs", "texts"}) fs::create_directories(root / sub);
  write_npy(join(root / "new_joints", id + ".npy"), joints);
  write_npy(join(root / "new_joint_vecs", id + ".npy"), humanml3d_features(motion));
  write_file_atomic(join(root / "texts", id + ".txt"), text);
}

void write_interhuman_scene(const std::string& root_text, const std::string& id, const std::vector<FloatArray>& people,
                            const std::vector<std::string>& descriptions) {
  const fs::path root(root_text);
  if (id.empty() || id.find_first_of("/\\") != std::string::npos)
    throw InvalidArgument("write_interhuman_scene: bad scene id '" + id + "'");
  if (people.empty()) throw InvalidArgument("write_interhuman_scene: scene " + id + " has no people");
  if (descriptions.empty()) throw InvalidArgument("write_interhuman_scene: scene " + id + " has no description");
  for (size_t k = 0; k < people.size(); ++k) {
    const FloatArray& f = people[k];
    if (f.shape.size() != 2 || f.shape[1] != kFeatureDim || f.rows() < 2)
      throw InvalidArgument("write_interhuman_scene: person " + std::to_string(k + 1) + " of " + id +
                            " is not a T x 262 matrix with T >= 2");
    if (f.rows() != people[0].rows())
      throw InvalidArgument("write_interhuman_scene: people of " + id + " have different frame counts");
    for (float v : f.data)
      if (!std::isfinite(v)) throw InvalidArgument("write_interhuman_scene: person " + std::to_string(k + 1) + " of " +
                                                   id + " has NaN or Inf values");
  }
  std::string text;
  for (const auto& d : descriptions) {
    if (d.find_first_of("\n\r") != std::string::npos || trim(d).empty())
      throw InvalidArgument("write_interhuman_scene: a description of " + id + " is empty or spans lines");
    text += d + "\n";
  }
  fs::create_directories(root / "annots");
  for (size_t k = 0; k < people.size(); ++k) {
    fs::path dir = root / "motions_processed" / ("person" + std::to_string(k + 1));
    fs::create_directories(dir);
    write_npy(join(dir, id + ".npy"), people[k]);
  }
  write_file_atomic(join(root / "annots", id + ".txt"), text);
}

void write_split(const std::string& path, const std::vector<std::string>& ids) {
  std::string text;
  for (const auto& id : ids) {
    if (trim(id).empty() || id.find_first_of("\n\r") != std::string::npos)
      throw InvalidArgument("write_split: empty or multi-line ID for " + path);
    text += id + "\n";
  }
  fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) fs::create_directories(parent);
  write_file_atomic(path, text);
}

std::vector<std::string> corpus_data_sets(const std::vector<std::string>& folders) {
  std::vector<std::string> out;
  for (const auto& f : folders) {
    if (!fs::is_directory(f)) throw DataError(f, "no such data folder");
    bool corpus = false;
    for (const char* name : {"humanml3d", "interhuman"})
      if (fs::is_directory(fs::path(f) / name)) {
        out.push_back((fs::path(f) / name).string());
        corpus = true;
      }
    if (!corpus) out.push_back(f);
  }
  return out;
}

}  // namespace umf
