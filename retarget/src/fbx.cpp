// Binary FBX 7.4 writer for animated skeletons.
//
// Format choices:
// - Version 7400: node records with 32-bit end offset / property count /
//   property bytes and a 13-byte zero sentinel closing every nested list
//   (7500 switched to 64-bit fields, which Blender 3.4 does not read).
//   Arrays are stored uncompressed (encoding 0).
// - Units: metres with UnitScaleFactor 100 (default) or centimetres with
//   UnitScaleFactor 1; either way readers that honour the factor see metres.
// - Axes: Y up, front +Z, coord +X (FBX's default), or Z up (front -Y,
//   Blender's own system) with the world turned +90 degrees about X, baked
//   into each agent's root bone.
// - Per agent: a Null model named after the agent (Blender turns it into the
//   armature object), one LimbNode model per bone with a LimbNode attribute,
//   Lcl Translation / Lcl Rotation holding the rest pose. No bind pose and no
//   mesh: without clusters Blender and Assimp take the rest from Lcl values.
// - Animation: one stack and one layer for all agents; a T curve node on the
//   root bone, an R curve node on every bone; Euler angles in degrees, order
//   XYZ (R = Rz * Ry * Rx, FBX's default) unless a bone's middle angle nears
//   gimbal lock, then the order that stays furthest from it (written as
//   RotationOrder; a Y-up root turning to face sideways needs this), and
//   kept continuous over time so interpolation between keys never spins.
//   One linear key per frame at frame / fps seconds in FBX ticks.
#include "umf/retarget/fbx.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>

#include <glm/gtc/quaternion.hpp>

#include "umf/atomic_file.h"
#include "umf/error.h"

namespace umf {

namespace {

constexpr uint32_t kFbxVersion = 7400;
constexpr int64_t kTicksPerSecond = 46186158000LL;
constexpr size_t kSentinelBytes = 13;
constexpr double kPi = 3.14159265358979323846;

// Fixed file id, creation time and footer id. FBX readers check that the three
// agree; tools that write FBX without the SDK use this one consistent triple,
// which also keeps the output byte-for-byte reproducible.
constexpr unsigned char kFileId[16] = {0x28, 0xb3, 0x2a, 0xeb, 0xb6, 0x24, 0xcc, 0xc2,
                                       0xbf, 0xc8, 0xb0, 0x2a, 0xa9, 0x2b, 0xfc, 0xf1};
constexpr const char* kCreationTime = "1970-01-01 10:00:00:000";
constexpr unsigned char kFooterId[16] = {0xfa, 0xbc, 0xab, 0x09, 0xd0, 0xc8, 0xd4, 0x66,
                                         0xb1, 0x76, 0xfb, 0x83, 0x1c, 0xf7, 0x26, 0x7e};
constexpr unsigned char kFooterMagic[16] = {0xf8, 0x5a, 0x8c, 0x6a, 0xde, 0xf5, 0xd9, 0x7e,
                                            0xec, 0xe9, 0x0c, 0xe3, 0x75, 0x8f, 0x29, 0x0b};

// Serialises the FBX node tree depth-first: begin() opens a node, typed
// calls append its properties, nested begin() calls add children, end()
// patches the node's header. Little-endian throughout (as the file says).
class FbxEncoder {
 public:
  FbxEncoder() {
    static const char kMagic[] = "Kaydara FBX Binary  ";  // 20 chars + NUL
    out_.append(kMagic, sizeof(kMagic));
    out_.push_back('\x1a');
    out_.push_back('\x00');
    put<uint32_t>(kFbxVersion);
  }

  FbxEncoder& begin(const std::string& name) {
    if (!open_.empty()) close_properties(open_.back()).has_children = true;
    Open node;
    node.header = out_.size();
    out_.append(12, '\0');  // end offset, property count, property bytes
    out_.push_back(static_cast<char>(name.size()));
    out_.append(name);
    node.properties_begin = out_.size();
    open_.push_back(node);
    return *this;
  }

  // Closes the node. `scope` forces the nested-list sentinel on a node with
  // properties but no children (readers expect it on a few node kinds).
  void end(bool scope = false) {
    Open& node = close_properties(open_.back());
    if (node.has_children || node.properties == 0 || scope) out_.append(kSentinelBytes, '\0');
    patch<uint32_t>(node.header, offset32(out_.size()));
    patch<uint32_t>(node.header + 4, node.properties);
    open_.pop_back();
  }

  // A leaf node with one property: `name: value`.
  template <typename T>
  void leaf(const std::string& name, const T& value) {
    begin(name);
    add(value);
    end();
  }

  FbxEncoder& add(bool v) { return property('C').put<uint8_t>(v ? 1 : 0); }
  FbxEncoder& add(int32_t v) { return property('I').put(v); }
  FbxEncoder& add(int64_t v) { return property('L').put(v); }
  FbxEncoder& add(double v) { return property('D').put(v); }
  FbxEncoder& add(const std::string& s) {
    property('S').put<uint32_t>(offset32(s.size()));
    out_.append(s);
    return *this;
  }
  FbxEncoder& add(const char* s) { return add(std::string(s)); }
  FbxEncoder& raw(const unsigned char* bytes, size_t n) {
    property('R').put<uint32_t>(offset32(n));
    out_.append(reinterpret_cast<const char*>(bytes), n);
    return *this;
  }
  FbxEncoder& add(const std::vector<float>& v) { return array('f', v); }
  FbxEncoder& add(const std::vector<double>& v) { return array('d', v); }
  FbxEncoder& add(const std::vector<int32_t>& v) { return array('i', v); }
  FbxEncoder& add(const std::vector<int64_t>& v) { return array('l', v); }

  // Ends the file: the top-level null record, then the footer (footer id,
  // padding to 16 bytes, version, reserved zeros, footer magic).
  std::string finish() {
    if (out_.size() > std::numeric_limits<uint32_t>::max() - 512)
      throw DataError("fbx", "the file would exceed FBX 7.4's 4 GiB limit");
    out_.append(kSentinelBytes, '\0');
    out_.append(reinterpret_cast<const char*>(kFooterId), sizeof(kFooterId));
    out_.append(4, '\0');
    size_t pad = 16 - out_.size() % 16;
    out_.append(pad, '\0');
    put<uint32_t>(kFbxVersion);
    out_.append(120, '\0');
    out_.append(reinterpret_cast<const char*>(kFooterMagic), sizeof(kFooterMagic));
    return std::move(out_);
  }

 private:
  struct Open {
    size_t header = 0;
    size_t properties_begin = 0;
    uint32_t properties = 0;
    bool properties_closed = false;
    bool has_children = false;
  };

  // Version 7400 stores offsets in 32 bits; finish() rejects larger files,
  // so nothing here needs to throw (end() runs from destructors).
  static uint32_t offset32(size_t n) {
    return static_cast<uint32_t>(std::min<size_t>(n, std::numeric_limits<uint32_t>::max()));
  }

  Open& close_properties(Open& node) {
    if (!node.properties_closed) {
      patch<uint32_t>(node.header + 8, offset32(out_.size() - node.properties_begin));
      node.properties_closed = true;
    }
    return node;
  }

  FbxEncoder& property(char type) {
    Open& node = open_.back();
    ++node.properties;
    out_.push_back(type);
    return *this;
  }

  template <typename T>
  FbxEncoder& array(char type, const std::vector<T>& v) {
    property(type);
    put<uint32_t>(offset32(v.size()));
    put<uint32_t>(0);  // encoding: uncompressed
    put<uint32_t>(offset32(v.size() * sizeof(T)));
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    return *this;
  }

  template <typename T>
  FbxEncoder& put(T v) {
    char bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof(T));  // x86-64 and ARM are little-endian, as FBX
    out_.append(bytes, sizeof(T));
    return *this;
  }

  template <typename T>
  void patch(size_t at, T v) {
    std::memcpy(&out_[at], &v, sizeof(T));
  }

  std::string out_;
  std::vector<Open> open_;
};

// Properties70 entries: P: name, type, label, flags, values...
class Properties70 {
 public:
  explicit Properties70(FbxEncoder& e) : e_(e) { e_.begin("Properties70"); }
  ~Properties70() { e_.end(); }

  void integer(const char* name, int32_t v) { p(name, "int", "Integer", "").add(v); e_.end(); }
  void enumeration(const char* name, int32_t v) { p(name, "enum", "", "").add(v); e_.end(); }
  void boolean(const char* name, bool v) { p(name, "bool", "", "").add(static_cast<int32_t>(v)); e_.end(); }
  void number(const char* name, double v) { p(name, "double", "Number", "").add(v); e_.end(); }
  void time(const char* name, int64_t v) { p(name, "KTime", "Time", "").add(v); e_.end(); }
  void string(const char* name, const std::string& v) { p(name, "KString", "", "").add(v); e_.end(); }
  void color(const char* name, double r, double g, double b) {
    p(name, "ColorRGB", "Color", "").add(r).add(g).add(b);
    e_.end();
  }
  // Animatable vector properties (Lcl Translation, Lcl Rotation, ...).
  void lcl(const char* name, const glm::dvec3& v) {
    p(name, name, "", "A").add(v.x).add(v.y).add(v.z);
    e_.end();
  }
  // Channel defaults of an animation curve node (d|X, d|Y, d|Z).
  void channel(const char* name, double v) { p(name, "Number", "", "A").add(v); e_.end(); }

 private:
  FbxEncoder& p(const char* name, const char* type, const char* label, const char* flags) {
    return e_.begin("P").add(name).add(type).add(label).add(flags);
  }
  FbxEncoder& e_;
};

// "name\x00\x01Class": how FBX stores an object's name with its class.
std::string object_name(const std::string& name, const char* cls) {
  std::string s = name;
  s.push_back('\x00');
  s.push_back('\x01');
  s += cls;
  return s;
}

int64_t ticks_at_frame(int frame, double fps) {
  return static_cast<int64_t>(std::llround(static_cast<double>(frame) * static_cast<double>(kTicksPerSecond) / fps));
}

// FBX rotation orders (the RotationOrder enum): "XYZ" turns about X first,
// then Y, then Z, i.e. R = Rz * Ry * Rx. Index = enum value (0 XYZ, 1 XZY,
// 2 YZX, 3 YXZ, 4 ZXY, 5 ZYX); entry = {first, middle, last} axis.
constexpr int kOrderAxes[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 2, 0}, {1, 0, 2}, {2, 0, 1}, {2, 1, 0}};

// Euler angles (radians, indexed by axis: x, y, z) of q in the given order.
glm::dvec3 euler(const glm::dquat& q, int order) {
  const int i = kOrderAxes[order][0], j = kOrderAxes[order][1], k = kOrderAxes[order][2];
  const glm::dmat3 m = glm::mat3_cast(glm::normalize(q));
  auto r = [&](int row, int col) { return m[col][row]; };
  // Cyclic orders (XYZ, YZX, ZXY) and the others differ only in signs.
  const double s = (order == 0 || order == 2 || order == 4) ? 1.0 : -1.0;
  double first, middle, last;
  const double sin_middle = -s * r(k, i);
  if (std::abs(sin_middle) < 1.0 - 1e-12) {
    middle = std::asin(sin_middle);
    first = std::atan2(s * r(k, j), r(k, k));
    last = std::atan2(s * r(j, i), r(i, i));
  } else {
    // Gimbal lock: only first +- last is defined; put it all in the first angle.
    middle = sin_middle > 0.0 ? kPi / 2 : -kPi / 2;
    first = std::atan2(-s * r(j, k), r(j, j));
    last = 0.0;
  }
  glm::dvec3 angles;
  angles[i] = first;
  angles[j] = middle;
  angles[k] = last;
  return angles;
}

double unwrap_near(double angle, double reference) {
  return angle - 2.0 * kPi * std::round((angle - reference) / (2.0 * kPi));
}

// Of the two Euler triples that give a rotation (first + pi, pi - middle,
// last + pi is the other), the one nearest the previous frame's, each angle
// unwrapped by whole turns: keys then interpolate the short way.
glm::dvec3 continuous_euler(const glm::dquat& q, int order, const glm::dvec3& previous) {
  const int i = kOrderAxes[order][0], j = kOrderAxes[order][1], k = kOrderAxes[order][2];
  glm::dvec3 a = euler(q, order);
  glm::dvec3 b = a;
  b[i] += kPi;
  b[j] = kPi - b[j];
  b[k] += kPi;
  auto settle = [&](glm::dvec3 e) {
    for (int c = 0; c < 3; ++c) e[c] = unwrap_near(e[c], previous[c]);
    return e;
  };
  a = settle(a);
  b = settle(b);
  auto distance = [&](const glm::dvec3& e) {
    return std::abs(e.x - previous.x) + std::abs(e.y - previous.y) + std::abs(e.z - previous.z);
  };
  return distance(b) < distance(a) ? b : a;
}

// The rotation order for one bone's rotations: XYZ (FBX's default) unless
// its middle angle comes near +-90 degrees (gimbal lock, where Euler keys
// jump and interpolate badly, e.g. a Y-up root turned to face sideways);
// then the order whose middle angle stays furthest from it.
int choose_rotation_order(const std::vector<glm::dquat>& rotations) {
  auto margin = [&](int order) {  // smallest cos(middle angle) over the rotations
    double worst = 1.0;
    for (const auto& q : rotations) worst = std::min(worst, std::cos(euler(q, order)[kOrderAxes[order][1]]));
    return worst;
  };
  const double xyz = margin(0);
  if (xyz >= 0.7) return 0;  // middle angle within about 45 degrees
  int best = 0;
  double best_margin = xyz;
  for (int order = 1; order < 6; ++order) {
    const double m = margin(order);
    if (m > best_margin + 1e-9) best = order, best_margin = m;
  }
  return best;
}

glm::dvec3 degrees(const glm::dvec3& radians) { return radians * (180.0 / kPi); }

// FBX's TimeMode enum for the common rates; 14 is "custom" (CustomFrameRate).
int32_t time_mode(double fps) {
  struct Rate { double fps; int32_t mode; };
  static const Rate kRates[] = {{120, 1}, {100, 2}, {60, 3}, {50, 4}, {48, 5}, {30, 6}, {25, 10}, {24, 11}, {96, 15}, {72, 16}};
  for (const auto& r : kRates)
    if (std::abs(fps - r.fps) < 1e-6) return r.mode;
  return 14;
}

// One agent's rest and keyed values, already in file axes and units.
struct AgentTrack {
  std::vector<glm::dvec3> rest_translation;               // per bone
  std::vector<int> rotation_order;                        // per bone, FBX RotationOrder
  std::vector<glm::dvec3> rest_rotation_degrees;          // per bone
  std::vector<glm::dvec3> root_translation;               // per frame
  std::vector<std::vector<glm::dvec3>> rotation_degrees;  // per bone, per frame
};

AgentTrack bake(const RigAnimation& a, const glm::dquat& world, double scale) {
  AgentTrack track;
  const int bones = a.rig.bone_count();
  const int frames = a.num_frames();
  // The world rotation turns the root bone: root local = W * T(t) * R(q) = T(W t) * R(W q).
  auto in_file = [&](int b, const glm::quat& q) { return b == 0 ? world * glm::dquat(q) : glm::dquat(q); };
  for (int f = 0; f < frames; ++f) track.root_translation.push_back(world * (glm::dvec3(a.root_translations[f]) * scale));
  track.rotation_degrees.assign(bones, {});
  std::vector<glm::dquat> rotations(frames + 1);
  for (int b = 0; b < bones; ++b) {
    glm::dvec3 t = glm::dvec3(a.rig.rest_translations[b]) * scale;
    track.rest_translation.push_back(b == 0 ? world * t : t);
    // The order is shared by the rest value and the curves (one property).
    rotations[frames] = in_file(b, a.rig.rest_rotations[b]);
    for (int f = 0; f < frames; ++f) rotations[f] = in_file(b, a.rotations[f][b]);
    const int order = choose_rotation_order(rotations);
    track.rotation_order.push_back(order);
    track.rest_rotation_degrees.push_back(degrees(euler(rotations[frames], order)));
    auto& curve = track.rotation_degrees[b];
    curve.reserve(frames);
    glm::dvec3 previous = euler(rotations[0], order);
    for (int f = 0; f < frames; ++f) {
      previous = continuous_euler(rotations[f], order, previous);
      curve.push_back(degrees(previous));
    }
  }
  return track;
}

// Unique object ids; 0 is the scene root.
class Ids {
 public:
  int64_t next() { return next_++; }
 private:
  int64_t next_ = 1000000000LL;
};

struct Connection {
  int64_t child;
  int64_t parent;
  std::string property;  // empty: object-object link
};

struct AgentIds {
  int64_t armature = 0, armature_attribute = 0;
  std::vector<int64_t> bones, attributes;
};

void write_header(FbxEncoder& e) {
  e.begin("FBXHeaderExtension");
  e.leaf("FBXHeaderVersion", int32_t{1003});
  e.leaf("FBXVersion", static_cast<int32_t>(kFbxVersion));
  e.leaf("EncryptionType", int32_t{0});
  e.begin("CreationTimeStamp");
  const int32_t stamp[] = {1000, 1970, 1, 1, 10, 0, 0, 0};
  const char* fields[] = {"Version", "Year", "Month", "Day", "Hour", "Minute", "Second", "Millisecond"};
  for (int i = 0; i < 8; ++i) e.leaf(fields[i], stamp[i]);
  e.end();
  e.leaf("Creator", std::string("umf (Unified Motion Flow) FBX writer"));
  e.begin("SceneInfo").add(object_name("GlobalInfo", "SceneInfo")).add("UserData");
  e.leaf("Type", std::string("UserData"));
  e.leaf("Version", int32_t{100});
  e.begin("MetaData");
  e.leaf("Version", int32_t{100});
  for (const char* field : {"Title", "Subject", "Author", "Keywords", "Revision", "Comment"}) e.leaf(field, std::string());
  e.end();
  { Properties70 p(e); p.string("DocumentUrl", "/scene.fbx"); }
  e.end();
  e.end();
  e.begin("FileId").raw(kFileId, sizeof(kFileId));
  e.end();
  e.leaf("CreationTime", std::string(kCreationTime));
  e.leaf("Creator", std::string("umf (Unified Motion Flow) FBX writer"));
}

void write_global_settings(FbxEncoder& e, const FbxWriteOptions& o, double fps, int64_t stop) {
  e.begin("GlobalSettings");
  e.leaf("Version", int32_t{1000});
  {
    Properties70 p(e);
    const bool z_up = o.up_axis == FbxUpAxis::kZ;
    p.integer("UpAxis", z_up ? 2 : 1);
    p.integer("UpAxisSign", 1);
    p.integer("FrontAxis", z_up ? 1 : 2);
    p.integer("FrontAxisSign", z_up ? -1 : 1);
    p.integer("CoordAxis", 0);
    p.integer("CoordAxisSign", 1);
    p.integer("OriginalUpAxis", z_up ? 2 : 1);
    p.integer("OriginalUpAxisSign", 1);
    const double unit = o.units == FbxUnits::kMetres ? 100.0 : 1.0;  // centimetres per file unit
    p.number("UnitScaleFactor", unit);
    p.number("OriginalUnitScaleFactor", unit);
    p.color("AmbientColor", 0, 0, 0);
    p.string("DefaultCamera", "Producer Perspective");
    p.enumeration("TimeMode", time_mode(fps));
    p.enumeration("TimeProtocol", 2);
    p.enumeration("SnapOnFrameMode", 0);
    p.time("TimeSpanStart", 0);
    p.time("TimeSpanStop", stop);
    p.number("CustomFrameRate", fps);
    p.enumeration("CurrentTimeMarker", -1);
  }
  e.end();
}

void write_documents(FbxEncoder& e, int64_t document_id, const std::string& take) {
  e.begin("Documents");
  e.leaf("Count", int32_t{1});
  e.begin("Document").add(document_id).add("Scene").add("Scene");
  {
    Properties70 p(e);
    p.string("ActiveAnimStackName", take);
  }
  e.leaf("RootNode", int64_t{0});
  e.end();
  e.end();
  e.begin("References");
  e.end();
}

void write_definitions(FbxEncoder& e, int32_t models, int32_t attributes, int32_t curve_nodes, int32_t curves) {
  struct Type { const char* name; int32_t count; };
  const Type types[] = {{"GlobalSettings", 1}, {"Model", models}, {"NodeAttribute", attributes},
                        {"AnimationStack", 1}, {"AnimationLayer", 1}, {"AnimationCurveNode", curve_nodes},
                        {"AnimationCurve", curves}};
  int32_t total = 0;
  for (const auto& t : types) total += t.count;
  e.begin("Definitions");
  e.leaf("Version", int32_t{100});
  e.leaf("Count", total);
  for (const auto& t : types) {
    e.begin("ObjectType").add(t.name);
    e.leaf("Count", t.count);
    e.end();
  }
  e.end();
}

void write_model(FbxEncoder& e, int64_t id, const std::string& name, const char* cls, const glm::dvec3& translation,
                 const glm::dvec3& rotation_degrees, int rotation_order = 0) {
  e.begin("Model").add(id).add(object_name(name, "Model")).add(cls);
  e.leaf("Version", int32_t{232});
  {
    Properties70 p(e);
    p.boolean("RotationActive", true);  // readers apply RotationOrder only when set
    if (rotation_order != 0) p.enumeration("RotationOrder", rotation_order);
    p.enumeration("InheritType", 1);
    p.integer("DefaultAttributeIndex", 0);
    p.lcl("Lcl Translation", translation);
    p.lcl("Lcl Rotation", rotation_degrees);
    p.lcl("Lcl Scaling", glm::dvec3(1.0));
  }
  e.leaf("Shading", true);
  e.leaf("Culling", std::string("CullingOff"));
  e.end();
}

void write_attribute(FbxEncoder& e, int64_t id, const std::string& name, const char* cls, const char* flags) {
  e.begin("NodeAttribute").add(id).add(object_name(name, "NodeAttribute")).add(cls);
  if (std::strcmp(cls, "LimbNode") == 0) {
    Properties70 p(e);
    p.number("Size", 1.0);
  }
  e.leaf("TypeFlags", std::string(flags));
  e.end();
}

// A curve node (T or R) on a model and its three channel curves.
void write_curves(FbxEncoder& e, Ids& ids, std::vector<Connection>& links, int64_t layer, int64_t model,
                  const char* kind, const char* property, const std::vector<int64_t>& times,
                  const std::vector<glm::dvec3>& values) {
  const int64_t node = ids.next();
  e.begin("AnimationCurveNode").add(node).add(object_name(kind, "AnimCurveNode")).add("");
  {
    Properties70 p(e);
    p.channel("d|X", values[0].x);
    p.channel("d|Y", values[0].y);
    p.channel("d|Z", values[0].z);
  }
  e.end();
  links.push_back({node, layer, ""});
  links.push_back({node, model, property});

  static const char* kChannels[] = {"d|X", "d|Y", "d|Z"};
  const int32_t keys = static_cast<int32_t>(times.size());
  std::vector<float> key_values(times.size());
  for (int axis = 0; axis < 3; ++axis) {
    for (size_t k = 0; k < times.size(); ++k) key_values[k] = static_cast<float>(values[k][axis]);
    const int64_t curve = ids.next();
    e.begin("AnimationCurve").add(curve).add(object_name("", "AnimCurve")).add("");
    e.leaf("Default", values[0][axis]);
    e.leaf("KeyVer", int32_t{4008});
    e.leaf("KeyTime", times);
    e.leaf("KeyValueFloat", key_values);
    // One attribute set shared by every key: linear interpolation (0x4).
    e.leaf("KeyAttrFlags", std::vector<int32_t>{0x4});
    e.leaf("KeyAttrDataFloat", std::vector<float>{0.0f, 0.0f, 0.0f, 0.0f});
    e.leaf("KeyAttrRefCount", std::vector<int32_t>{keys});
    e.end();
    links.push_back({curve, node, kChannels[axis]});
  }
}

std::string encode_fbx(const std::vector<RigAnimation>& agents, const FbxWriteOptions& options) {
  const double fps = agents[0].fps;
  const double scale = options.units == FbxUnits::kMetres ? 1.0 : 100.0;
  const glm::dquat world = options.up_axis == FbxUpAxis::kZ ? glm::angleAxis(kPi / 2, glm::dvec3(1, 0, 0))
                                                            : glm::dquat(1, 0, 0, 0);
  int max_frames = 0;
  int32_t models = 0, curve_nodes = 0;
  for (const auto& a : agents) {
    max_frames = std::max(max_frames, a.num_frames());
    models += 1 + a.rig.bone_count();
    curve_nodes += 1 + a.rig.bone_count();
  }
  const int64_t stop = ticks_at_frame(max_frames - 1, fps);
  const std::string take =
      !options.take_name.empty() ? options.take_name : agents.size() == 1 ? agents[0].name : "Take 001";

  FbxEncoder e;
  Ids ids;
  write_header(e);
  write_global_settings(e, options, fps, stop);
  write_documents(e, ids.next(), take);
  write_definitions(e, models, models, curve_nodes, 3 * curve_nodes);

  std::vector<Connection> links;
  e.begin("Objects");
  std::vector<AgentIds> agent_ids;
  std::vector<AgentTrack> tracks;
  for (const auto& a : agents) {
    tracks.push_back(bake(a, world, scale));
    const AgentTrack& track = tracks.back();
    AgentIds id;
    id.armature = ids.next();
    id.armature_attribute = ids.next();
    write_model(e, id.armature, a.name, "Null", glm::dvec3(0.0), glm::dvec3(0.0));
    write_attribute(e, id.armature_attribute, a.name, "Null", "Null");
    links.push_back({id.armature, 0, ""});
    links.push_back({id.armature_attribute, id.armature, ""});
    for (int b = 0; b < a.rig.bone_count(); ++b) {
      const std::string name = options.namespace_bones ? a.name + ":" + a.rig.bone_names[b] : a.rig.bone_names[b];
      id.bones.push_back(ids.next());
      id.attributes.push_back(ids.next());
      write_model(e, id.bones[b], name, "LimbNode", track.rest_translation[b], track.rest_rotation_degrees[b],
                  track.rotation_order[b]);
      write_attribute(e, id.attributes[b], name, "LimbNode", "Skeleton");
      links.push_back({id.bones[b], b == 0 ? id.armature : id.bones[a.rig.parents[b]], ""});
      links.push_back({id.attributes[b], id.bones[b], ""});
    }
    agent_ids.push_back(id);
  }

  const int64_t stack = ids.next(), layer = ids.next();
  e.begin("AnimationStack").add(stack).add(object_name(take, "AnimStack")).add("");
  {
    Properties70 p(e);
    p.time("LocalStart", 0);
    p.time("LocalStop", stop);
    p.time("ReferenceStart", 0);
    p.time("ReferenceStop", stop);
  }
  e.end();
  e.begin("AnimationLayer").add(layer).add(object_name("BaseLayer", "AnimLayer")).add("");
  e.end(/*scope=*/true);
  links.push_back({layer, stack, ""});

  for (size_t i = 0; i < agents.size(); ++i) {
    const RigAnimation& a = agents[i];
    const AgentTrack& track = tracks[i];
    std::vector<int64_t> times(a.num_frames());
    for (int f = 0; f < a.num_frames(); ++f) times[f] = ticks_at_frame(f, fps);
    write_curves(e, ids, links, layer, agent_ids[i].bones[0], "T", "Lcl Translation", times, track.root_translation);
    for (int b = 0; b < a.rig.bone_count(); ++b)
      write_curves(e, ids, links, layer, agent_ids[i].bones[b], "R", "Lcl Rotation", times, track.rotation_degrees[b]);
  }
  e.end();  // Objects

  e.begin("Connections");
  for (const auto& c : links) {
    e.begin("C").add(c.property.empty() ? "OO" : "OP").add(c.child).add(c.parent);
    if (!c.property.empty()) e.add(c.property);
    e.end();
  }
  e.end();

  e.begin("Takes");
  e.leaf("Current", take);
  e.begin("Take").add(take);
  e.leaf("FileName", take + ".tak");
  e.begin("LocalTime").add(int64_t{0}).add(stop);
  e.end();
  e.begin("ReferenceTime").add(int64_t{0}).add(stop);
  e.end();
  e.end();
  e.end();
  return e.finish();
}

}  // namespace

void write_fbx(const std::string& path, const std::vector<RigAnimation>& agents, const FbxWriteOptions& options) {
  validate_animations(agents, path);
  std::string bytes;
  try {
    bytes = encode_fbx(agents, options);
  } catch (const DataError& e) {
    throw DataError(path, e.what());
  }
  write_file_atomic(path, bytes);
}

}  // namespace umf
