#include "umf/retarget/agent_separation.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <thread>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "umf/retarget/body_capsules.h"
#include "umf/retarget/striped_threads.h"

namespace umf {
namespace {

// Bones (named by the joint they end at) that must not interpenetrate: pelvis
// sphere, hips, spine, neck, head, the shoulder girdle (collar bones out to
// the shoulder joints), thighs and shins. The spine's capsules alone make a
// chest 22 cm wide, which let two people walking side by side merge at the
// shoulders; the girdle gives it a real shoulder width. Upper arms, forearms
// and hands stay free for contact; feet are left out too: they are planted
// and shifting them would only slide them.
constexpr std::array<int, 16> kTrunkBones = {kPelvis,      kLeftHip,      kRightHip,  kSpine1,    kSpine2,
                                             kSpine3,      kNeck,         kHead,      kLeftCollar, kRightCollar,
                                             kLeftShoulder, kRightShoulder, kLeftKnee, kRightKnee, kLeftAnkle,
                                             kRightAnkle};

glm::vec3 bone_start(const JointPositions& p, int joint) { return joint == 0 ? p[0] : p[smpl_parents()[joint]]; }

constexpr size_t kBones = kTrunkBones.size();

// The trunk bones of one pose as segments: as points, for the push
// direction, and by coordinate, for the all-pairs kernel below. bound: half
// the length plus the capsule radius, the radius of a sphere around the
// bone's centre that holds its capsule.
struct TrunkSegments {
  std::array<glm::vec3, kBones> start, end;
  std::array<float, kBones> start_x, start_y, start_z, along_x, along_y, along_z;  // start, end - start
  std::array<float, kBones> centre_x, centre_y, centre_z, length2, radius, bound;
};

TrunkSegments trunk_segments(const JointPositions& p) {
  TrunkSegments s;
  for (size_t i = 0; i < kBones; ++i) {
    s.start[i] = bone_start(p, kTrunkBones[i]);
    s.end[i] = p[kTrunkBones[i]];
    const glm::vec3 along = s.end[i] - s.start[i], centre = 0.5f * (s.start[i] + s.end[i]);
    s.start_x[i] = s.start[i].x, s.start_y[i] = s.start[i].y, s.start_z[i] = s.start[i].z;
    s.along_x[i] = along.x, s.along_y[i] = along.y, s.along_z[i] = along.z;
    s.centre_x[i] = centre.x, s.centre_y[i] = centre.y, s.centre_z[i] = centre.z;
    s.length2[i] = glm::dot(along, along);
    s.radius[i] = bone_radius(kTrunkBones[i]);
    s.bound[i] = 0.5f * glm::length(along) + s.radius[i];
  }
  return s;
}

// One float per trunk bone of the other pose: 16 lanes (one AVX-512
// register, two AVX2 ones, four SSE ones).
typedef float BoneLanes __attribute__((vector_size(kBones * sizeof(float))));
typedef int32_t BoneIndexLanes __attribute__((vector_size(kBones * sizeof(int32_t))));

// x clamped to [0, 1], in place (by reference: see deepest_pair).
inline void clamp_to_unit(BoneLanes& x) {
  const BoneLanes zero{}, one = zero + 1.0f;
  x = x < zero ? zero : x;
  x = x > one ? one : x;
}

// Square roots of the 16 lanes, in place.
inline void square_root(BoneLanes& x) {
  for (size_t j = 0; j < kBones; ++j) x[j] = std::sqrt(x[j]);
}

struct DeepestPair {
  float depth = -std::numeric_limits<float>::infinity();  // radii + clearance - distance
  int pair = -1;                                           // i * 16 + j: bone i of a, bone j of b
  float highest_bound = -std::numeric_limits<float>::infinity();  // of any pair's bounding spheres
};

// The deepest of all 16 x 16 trunk bone pairs of poses a and b, b moved by
// `offset`, each pair's closest points found as closest_points does
// (body_capsules.h), for all bones of b at once. With `bounded_only`, only
// pairs whose bounding spheres come within the clearance count. Ties go to
// the lower pair. Vectors stay inside: passed by value, they would change
// the calling convention between the clones.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) DeepestPair deepest_pair(
    const TrunkSegments& a, const TrunkSegments& b, glm::vec3 offset, float clearance, bool bounded_only) {
  constexpr float kDegenerate = 1e-10f;
  BoneLanes q_x, q_y, q_z, e_x, e_y, e_z, e, radius_b, centre_x, centre_y, centre_z, bound_b;
  auto load = [](BoneLanes& v, const std::array<float, kBones>& x) { std::memcpy(&v, x.data(), sizeof v); };
  load(q_x, b.start_x), load(q_y, b.start_y), load(q_z, b.start_z);
  load(e_x, b.along_x), load(e_y, b.along_y), load(e_z, b.along_z);
  load(e, b.length2), load(radius_b, b.radius), load(bound_b, b.bound);
  load(centre_x, b.centre_x), load(centre_y, b.centre_y), load(centre_z, b.centre_z);
  q_x += offset.x, q_y += offset.y, q_z += offset.z;
  centre_x += offset.x, centre_y += offset.y, centre_z += offset.z;
  const BoneLanes zero{}, one = zero + 1.0f, none = zero - std::numeric_limits<float>::infinity();
  BoneIndexLanes lane{};
  for (int j = 0; j < static_cast<int>(kBones); ++j) lane[j] = j;
  BoneLanes best = none, highest = none;
  BoneIndexLanes best_pair = lane;
  for (size_t i = 0; i < kBones; ++i) {
    const BoneLanes gap_x = centre_x - a.centre_x[i], gap_y = centre_y - a.centre_y[i], gap_z = centre_z - a.centre_z[i];
    BoneLanes gap = gap_x * gap_x + gap_y * gap_y + gap_z * gap_z;
    square_root(gap);
    const BoneLanes bound = a.bound[i] + bound_b + clearance - gap;
    highest = bound > highest ? bound : highest;
    if (bounded_only) {
      // No bone of b near enough to bone i to count: its row is skipped.
      const BoneIndexLanes near = bound >= zero;
      int32_t any = 0;
      for (size_t j = 0; j < kBones; ++j) any |= near[j];
      if (!any) continue;
    }
    // Bone i from p0 along d1, the bones of b from q0 along d2; r = p0 - q0.
    const BoneLanes r_x = a.start_x[i] - q_x, r_y = a.start_y[i] - q_y, r_z = a.start_z[i] - q_z;
    const float A = a.length2[i];
    const BoneLanes f = e_x * r_x + e_y * r_y + e_z * r_z;
    // The parameters along each bone of its closest points, s on bone i and
    // t on the bones of b; a bone shorter than 1e-5 m is a point.
    BoneLanes s = zero, t = f / e;
    clamp_to_unit(t);
    t = e >= kDegenerate ? t : zero;
    if (A >= kDegenerate) {
      const float d_x = a.along_x[i], d_y = a.along_y[i], d_z = a.along_z[i];
      const BoneLanes c = d_x * r_x + d_y * r_y + d_z * r_z, b_dot = d_x * e_x + d_y * e_y + d_z * e_z;
      const BoneLanes denom = A * e - b_dot * b_dot;
      BoneLanes s0 = (b_dot * f - c * e) / denom;
      clamp_to_unit(s0);
      s0 = denom > kDegenerate ? s0 : zero;
      const BoneLanes t0 = (b_dot * s0 + f) / e;
      BoneLanes t_clamped = t0;
      clamp_to_unit(t_clamped);
      // t left [0, 1]: s for the nearer end of the bones of b.
      BoneLanes s1 = (b_dot * t_clamped - c) / A, s_point = -c / A;
      clamp_to_unit(s1);
      clamp_to_unit(s_point);
      s1 = t0 < zero || t0 > one ? s1 : s0;
      s = e < kDegenerate ? s_point : s1;
      t = e < kDegenerate ? zero : t_clamped;
    }
    const BoneLanes w_x = r_x + s * a.along_x[i] - t * e_x, w_y = r_y + s * a.along_y[i] - t * e_y,
                    w_z = r_z + s * a.along_z[i] - t * e_z;
    BoneLanes distance = w_x * w_x + w_y * w_y + w_z * w_z;
    square_root(distance);
    BoneLanes depth = a.radius[i] + radius_b + clearance - distance;
    if (bounded_only) depth = bound >= zero ? depth : none;
    const BoneIndexLanes pair = lane + static_cast<int32_t>(i * kBones);
    const auto deeper = depth > best;
    best = deeper ? depth : best;
    best_pair = deeper ? pair : best_pair;
  }
  DeepestPair out;
  for (size_t j = 0; j < kBones; ++j) {
    out.highest_bound = std::max(out.highest_bound, highest[j]);
    if (best[j] > out.depth || (best[j] == out.depth && best_pair[j] < out.pair)) {
      out.depth = best[j];
      out.pair = best_pair[j];
    }
  }
  return out;
}

struct Contact {
  float depth = 0.0f;  // radii + clearance - distance; <= 0 when apart
  glm::vec2 push{0.0f};  // horizontal unit direction from a to b, zero when undetermined
};

// b relative to a, each shifted horizontally.
glm::vec3 relative_offset(glm::vec2 shift_a, glm::vec2 shift_b) {
  return glm::vec3(shift_b.x - shift_a.x, 0.0f, shift_b.y - shift_a.y);
}

// A contact's depth from its bounded deepest pair. Bone pairs whose bounding
// spheres are apart by more than the clearance cannot be the deepest contact
// of two touching bodies; the highest bound is then what clearing_distance
// needs: no contact before b moves that far.
float depth_of(const DeepestPair& deepest) {
  return deepest.highest_bound < 0.0f ? deepest.highest_bound : deepest.depth;
}

// The depth of deepest_contact alone.
float contact_depth(const TrunkSegments& a, glm::vec2 shift_a, const TrunkSegments& b, glm::vec2 shift_b,
                    float clearance) {
  return depth_of(deepest_pair(a, b, relative_offset(shift_a, shift_b), clearance, true));
}

// The deepest trunk contact between poses a and b, each shifted
// horizontally, among the bone pairs whose bounding spheres come within the
// clearance; when none do, the highest bound (below 0), by which b can move
// before any pair might.
Contact deepest_contact(const TrunkSegments& a, glm::vec2 shift_a, const TrunkSegments& b, glm::vec2 shift_b,
                        float clearance) {
  const glm::vec3 offset = relative_offset(shift_a, shift_b);
  const DeepestPair deepest = deepest_pair(a, b, offset, clearance, true);
  Contact best;
  best.depth = depth_of(deepest);
  if (best.depth <= 0.0f) return best;
  const size_t i = static_cast<size_t>(deepest.pair) / kBones, j = static_cast<size_t>(deepest.pair) % kBones;
  const auto c = closest_points(a.start[i], a.end[i], b.start[j] + offset, b.end[j] + offset);
  glm::vec2 d(c.on_q.x - c.on_p.x, c.on_q.z - c.on_p.z);
  if (glm::length(d) < 1e-3f) {
    // Centred on each other: fall back to the pelvises.
    const glm::vec3 pelvis_gap = b.start[0] + offset - a.start[0];
    d = glm::vec2(pelvis_gap.x, pelvis_gap.z);
  }
  if (glm::length(d) >= 1e-3f) best.push = glm::normalize(d);
  return best;
}

// Horizontal reach of a pose's trunk capsules around its pelvis, for quick
// rejection: every trunk bone runs between trunk joints, and no capsule is
// wider than 0.11 m (body_capsules.cpp; a test holds it there), so a gap
// between two reaches is a gap between all their capsules, with 2 cm to
// spare that the searches' skipping of pairs relies on.
float trunk_reach(const JointPositions& p) {
  float reach = 0.0f;
  for (int j : kTrunkBones) reach = std::max(reach, glm::length(glm::vec2(p[j].x - p[0].x, p[j].z - p[0].z)));
  return reach + 0.12f;
}

// Zero-phase Gaussian smoothing over time, edges clamped.
std::vector<glm::vec2> smoothed(const std::vector<glm::vec2>& x, float sigma_frames) {
  if (sigma_frames <= 0.0f) return x;
  const int radius = static_cast<int>(std::ceil(3.0f * sigma_frames)), T = static_cast<int>(x.size());
  std::vector<float> w(static_cast<size_t>(2 * radius + 1));
  for (int k = -radius; k <= radius; ++k) w[static_cast<size_t>(k + radius)] = std::exp(-0.5f * k * k / (sigma_frames * sigma_frames));
  std::vector<glm::vec2> out(x.size(), glm::vec2(0.0f));
  for (int t = 0; t < T; ++t) {
    float total = 0.0f;
    for (int k = -radius; k <= radius; ++k) {
      int s = std::clamp(t + k, 0, T - 1);
      out[static_cast<size_t>(t)] += w[static_cast<size_t>(k + radius)] * x[static_cast<size_t>(s)];
      total += w[static_cast<size_t>(k + radius)];
    }
    out[static_cast<size_t>(t)] /= total;
  }
  return out;
}

// Each frame takes the largest push within `radius` frames of it. Smoothing
// a brief push alone spreads it thin, so the frames in contact would get only
// a fraction of it and need many more iterations; widened first, they get
// nearly all of it.
std::vector<glm::vec2> widened(const std::vector<glm::vec2>& x, int radius) {
  const int T = static_cast<int>(x.size());
  std::vector<glm::vec2> out(x.size(), glm::vec2(0.0f));
  for (int t = 0; t < T; ++t) {
    float largest = 0.0f;
    for (int s = std::max(0, t - radius); s <= std::min(T - 1, t + radius); ++s) {
      const float length = glm::length(x[static_cast<size_t>(s)]);
      if (length > largest) {
        largest = length;
        out[static_cast<size_t>(t)] = x[static_cast<size_t>(s)];
      }
    }
  }
  return out;
}

// Directions a person may step aside in, besides the contacts' own.
constexpr int kStepDirections = 16;
// Frames of a stretch of contact the direction is chosen on.
constexpr int kSampledFrames = 8;
// Another direction than the contacts' own is taken where it needs less than
// this share of the own direction's move.
constexpr float kOwnDirectionShare = 0.6f;
// Iterations of local steps before a mover is moved as a whole instead.
constexpr int kLocalIterations = 3;

glm::vec2 step_direction(int k) {
  const float angle = 2.0f * 3.14159265f * static_cast<float>(k) / static_cast<float>(kStepDirections);
  return glm::vec2(std::cos(angle), std::sin(angle));
}

// Items run on the pool's threads, each thread taking the next item: the
// items (pairs, directions, frames) differ in cost by far more than the
// threads' share of them would even out.
void run_claimed(int count, int workers, const std::function<void(int)>& fn) {
  umf::run_claimed(count, workers, [&](int i, int) { fn(i); });
}

// Frames of one pair a thread takes at a time when contacts are measured.
constexpr int kFramesPerItem = 16;
// Blocks per thread a round of a search over many frames is cut into.
constexpr int kBlocksPerWorker = 4;

// The least of the moves found so far by searches running at once: each
// search gives up past it. A search that gives up would not have been the
// shortest, and one that does not is exact, so the shortest, and the lowest
// direction among equals, is the same on any number of threads as when the
// searches ran one after another.
class SharedBound {
 public:
  explicit SharedBound(float value) : value_(value) {}
  float get() const { return value_.load(std::memory_order_relaxed); }
  void lower_to(float value) {
    float current = value_.load(std::memory_order_relaxed);
    while (value < current && !value_.compare_exchange_weak(current, value, std::memory_order_relaxed)) {
    }
  }

 private:
  std::atomic<float> value_;
};

// The lowest index of the least of `values` from `begin` on, and that value.
std::pair<size_t, float> least_from(const std::vector<float>& values, size_t begin) {
  const auto least = std::min_element(values.begin() + static_cast<std::ptrdiff_t>(begin), values.end());
  return {static_cast<size_t>(least - values.begin()), *least};
}

// How far along a direction a person must move before `depth(t, r)` (how
// deep they come into anyone's clearance at frame t after moving r) is no
// longer positive at any of `frames` frames; infinity past `farthest` (3 m at
// most). A move of r changes every gap by at most r: a frame in contact by d
// stays in contact for the next d, a frame clear by g stays clear for the
// next g. So the move jumps past every contact known, and a frame is looked
// at again only once a move could have changed its answer.
float clearing_distance(int frames, const std::function<float(int, float)>& depth, float farthest = 3.0f,
                        int workers = 1) {
  constexpr float kMargin = 0.002f;
  farthest = std::min(farthest, 3.0f);
  std::vector<float> clear_until(static_cast<size_t>(frames), -1.0f), blocked_until(static_cast<size_t>(frames), 0.0f);
  // The frames of a round are independent: on several workers they are
  // looked at in blocks, each taken by the next free thread.
  const int blocks = workers > 1 ? std::min(frames, kBlocksPerWorker * workers) : 1;
  std::vector<float> block_next(static_cast<size_t>(blocks));
  std::vector<char> block_clear(static_cast<size_t>(blocks));
  std::atomic<bool> too_far{false};
  float r = 0.0f;
  auto look_at_block = [&](int block) {
    float next = r;
    bool clear = true;
    for (int t = block * frames / blocks; t < (block + 1) * frames / blocks && !too_far; ++t) {
      if (r <= clear_until[t]) continue;
      if (r >= blocked_until[t]) {
        const float d = depth(t, r);
        if (d <= 0.0f) {
          clear_until[t] = r - d;
          continue;
        }
        blocked_until[t] = r + d;
      }
      clear = false;
      next = std::max(next, blocked_until[t]);
      // The next move would already go past `farthest`: the other frames cannot change that.
      if (next + kMargin > farthest) too_far = true;
    }
    block_next[block] = next;
    block_clear[block] = clear;
  };
  for (int round = 0; round < 64 && r <= farthest; ++round) {
    if (blocks == 1) look_at_block(0);
    else run_claimed(blocks, workers, look_at_block);
    if (too_far) return std::numeric_limits<float>::infinity();
    if (std::all_of(block_clear.begin(), block_clear.end(), [](char c) { return c != 0; })) return r;
    r = *std::max_element(block_next.begin(), block_next.end()) + kMargin;
  }
  return std::numeric_limits<float>::infinity();
}

}  // namespace

double trunk_overlap(const JointPositions& a, const JointPositions& b) {
  return std::max(0.0f, deepest_contact(trunk_segments(a), glm::vec2(0.0f), trunk_segments(b), glm::vec2(0.0f), 0.0f).depth);
}

double trunk_gap(const JointPositions& a, const JointPositions& b) {
  return -deepest_pair(trunk_segments(a), trunk_segments(b), glm::vec3(0.0f), 0.0f, false).depth;
}

SeparationReport separate_agents(Scene& scene, const SeparationOptions& o) {
  SeparationReport report;
  const int N = static_cast<int>(scene.agents.size()), T = scene.num_frames();
  if (N < 2 || T == 0) {
    report.converged = true;
    return report;
  }
  validate_scene(scene, "separate_agents");
  const float sigma_frames = std::isfinite(scene.fps) && scene.fps > 0.0f
                                 ? std::min(o.smoothing_seconds * scene.fps, static_cast<float>(T))
                                 : 0.0f;
  std::vector<std::vector<float>> reach(static_cast<size_t>(N), std::vector<float>(static_cast<size_t>(T)));
  std::vector<std::vector<TrunkSegments>> segments(static_cast<size_t>(N), std::vector<TrunkSegments>(static_cast<size_t>(T)));
  for (int k = 0; k < N; ++k)
    for (int t = 0; t < T; ++t) {
      reach[k][t] = trunk_reach(scene.agents[k].joints.frames[t]);
      segments[k][t] = trunk_segments(scene.agents[k].joints.frames[t]);
    }
  std::vector<std::vector<glm::vec2>> shift(static_cast<size_t>(N), std::vector<glm::vec2>(static_cast<size_t>(T), glm::vec2(0.0f)));
  const int workers = std::max(1, o.threads > 0 ? o.threads : static_cast<int>(std::thread::hardware_concurrency()));

  struct Pair {
    int a, b;
    float clearance;
  };
  auto pair_of = [&](int a, int b) {
    return Pair{a, b, b >= 2 ? std::max(o.clearance_m, o.later_agent_clearance_m) : o.clearance_m};
  };
  // How far the reaches of pair (a, b) come into the clearance at frame t,
  // with b moved by `extra` beyond its shift. No capsule comes deeper: a
  // capsule point is within reach - 0.12 m of its pelvis, and no radius
  // passes 0.11 m, so every contact is 2 cm or more shallower.
  auto reach_depth = [&](const Pair& pair, int t, glm::vec2 extra) {
    const int a = pair.a, b = pair.b;
    const glm::vec3& pa = scene.agents[a].joints.frames[t][0];
    const glm::vec3& pb = scene.agents[b].joints.frames[t][0];
    const glm::vec2 sb = shift[b][t] + extra;  // added first, as deepest_contact's offset is
    const glm::vec2 apart = glm::vec2(pb.x, pb.z) + sb - glm::vec2(pa.x, pa.z) - shift[a][t];
    return (reach[a][t] + reach[b][t] + pair.clearance) - glm::length(apart);
  };
  // The deepest contact of pair (a, b) at frame t, with b moved by `extra` beyond its shift.
  auto contact_at = [&](const Pair& pair, int t, glm::vec2 extra) {
    // Too far apart for any trunk capsules to come within the clearance: how
    // far the reaches are from it is how far b may move before they might, as
    // the highest bound of deepest_contact is (searches skip the frame until then).
    const float reaches = reach_depth(pair, t, extra);
    if (reaches < 0.0f) {
      Contact far;
      far.depth = reaches;
      return far;
    }
    return deepest_contact(segments[pair.a][t], shift[pair.a][t], segments[pair.b][t], shift[pair.b][t] + extra,
                           pair.clearance);
  };
  const int items_per_pair = (T + kFramesPerItem - 1) / kFramesPerItem;
  auto deepest_overlap = [&](const std::vector<Pair>& pairs) {
    std::vector<float> worst(pairs.size() * static_cast<size_t>(items_per_pair), 0.0f);
    run_claimed(static_cast<int>(worst.size()), workers, [&](int item) {
      const Pair& pair = pairs[static_cast<size_t>(item / items_per_pair)];
      const int first = (item % items_per_pair) * kFramesPerItem;
      for (int t = first; t < std::min(T, first + kFramesPerItem); ++t)
        // A contact overlaps more than the worst so far only where the pair's reaches do.
        if (reach_depth(pair, t, glm::vec2(0.0f)) - pair.clearance > worst[item])
          worst[item] = std::max(worst[item], contact_at(pair, t, glm::vec2(0.0f)).depth - pair.clearance);
    });
    return static_cast<double>(*std::max_element(worst.begin(), worst.end()));
  };
  if (o.measure_overlap_before) {
    std::vector<Pair> all;
    for (int a = 0; a < N; ++a)
      for (int b = a + 1; b < N; ++b) all.push_back(pair_of(a, b));
    report.overlap_before_m = deepest_overlap(all);
  }

  // People are placed in the order they were generated, as S-Flow made each
  // one against those before it: the second against the first, the two
  // sharing each move, then every later one alone against all before it,
  // who stay where they are. (Moving everyone at once, a crowd never
  // settled: people pushed out of one neighbour into another, back and forth.)
  report.converged = true;
  for (int mover = 1; mover < N; ++mover) {
    std::vector<Pair> pairs;
    for (int a = 0; a < mover; ++a) pairs.push_back(pair_of(a, mover));
    // How deep the mover, moved by `extra`, comes into anyone's clearance at frame t.
    // No pair comes deeper than its reaches: the pairs' reaches are measured
    // first, and only the pairs whose reaches pass the deepest found so far
    // are measured further, deepest reaches first.
    auto depth_at = [&](int t, glm::vec2 extra) {
      float depth = -std::numeric_limits<float>::infinity();
      thread_local std::vector<std::pair<float, int>> reaching;  // reaches at or past the clearance, pair
      reaching.clear();
      for (size_t index = 0; index < pairs.size(); ++index) {
        const float reaches = reach_depth(pairs[index], t, extra);
        if (reaches < 0.0f) depth = std::max(depth, reaches);  // what contact_at gives
        else reaching.emplace_back(reaches, static_cast<int>(index));
      }
      std::sort(reaching.begin(), reaching.end(), std::greater<>());
      for (const auto& [reaches, index] : reaching) {
        if (reaches <= depth) break;
        const Pair& pair = pairs[static_cast<size_t>(index)];
        depth = std::max(depth, contact_depth(segments[pair.a][t], shift[pair.a][t], segments[pair.b][t],
                                              shift[pair.b][t] + extra, pair.clearance));
      }
      return depth;
    };
    // Moves the mover by one offset for the whole clip, the shortest over the
    // step directions that clears everyone at every frame: at once when it is
    // in contact for most of the clip (walking along with the others, or
    // generated on top of them), or when local steps have not placed it
    // (inside a crowd, stepping out of one person into the next). The local
    // steps' mean move, or else the contacts' mean direction, is tried first:
    // often nearly the best, it lets the search give up early on every
    // direction longer than it. `depth` and `normal` are the mover's contacts
    // where it stands, `deepest` its depth_at there; `unmoved`: it has not
    // been moved yet.
    auto move_as_a_whole = [&](bool unmoved, const std::vector<float>& depth, const std::vector<glm::vec2>& normal,
                               const std::vector<float>& deepest) {
      const std::vector<glm::vec2> stepped_mover = shift[mover], stepped_first = shift[0];
      glm::vec2 mean_move(0.0f), mean_push(0.0f);
      for (int t = 0; t < T; ++t) {
        mean_move += shift[mover][t] - (mover == 1 ? shift[0][t] : glm::vec2(0.0f));
        mean_push += normal[t];
        shift[mover][t] = glm::vec2(0.0f);
        if (mover == 1) shift[0][t] = glm::vec2(0.0f);
      }
      // Every other step direction first; the two beside the best of them after.
      std::vector<glm::vec2> candidates;
      std::vector<int> step_of;  // the candidate's step direction, -1 for the first guess
      if (glm::length(mean_move) > 1e-4f) candidates.push_back(glm::normalize(mean_move));
      else if (glm::length(mean_push) > 1e-4f) candidates.push_back(glm::normalize(mean_push));
      step_of.assign(candidates.size(), -1);
      for (int k = 0; k < kStepDirections; k += 2) {
        candidates.push_back(step_direction(k));
        step_of.push_back(k);
      }
      // Every other frame: what a frame between two clear ones still lacks, the local steps after it add.
      // Every search starts from the mover unmoved, the same for all directions: measured once, or, when
      // it has not been moved yet, already measured where it stands.
      std::vector<float> standing((T + 1) / 2);
      if (unmoved)
        for (size_t i = 0; i < standing.size(); ++i) standing[i] = deepest[2 * i];
      else
        run_claimed(static_cast<int>(standing.size()), workers, [&](int i) { standing[i] = depth_at(2 * i, glm::vec2(0.0f)); });
      // Inside a parallel region (one direction a thread) the frames run on that thread alone.
      auto whole_clip_distance = [&](const glm::vec2& direction, float farthest) {
        return clearing_distance(
            (T + 1) / 2, [&](int i, float r) { return r == 0.0f ? standing[i] : depth_at(2 * i, r * direction); },
            farthest, workers);
      };
      // As for a stretch, the first candidate keeps how the people stood
      // (walking side by side stays side by side) unless another direction
      // needs less than kOwnDirectionShare of its move.
      const float share = candidates.size() > kStepDirections / 2 ? kOwnDirectionShare : 1.0f;
      const float inf = std::numeric_limits<float>::infinity();
      // No offset clears with less than the deepest contact: when the first
      // candidate needs little more, no other can beat it. (Only an unmoved
      // mover's depths are those of the place the search starts from.)
      float least_possible = 0.0f;
      if (unmoved)
        for (int t = 0; t < T; t += 2) least_possible = std::max(least_possible, depth[t]);
      // The first candidate's frames on all threads, then the others a
      // thread each, giving up past share times the first one's move or past
      // the shortest of theirs so far.
      std::vector<float> distances(candidates.size(), inf);
      distances[0] = whole_clip_distance(candidates[0], 3.0f);
      if (share * distances[0] > least_possible) {
        SharedBound others_bound(share * distances[0]);
        run_claimed(static_cast<int>(candidates.size()) - 1, workers, [&](int i) {
          const size_t k = static_cast<size_t>(i) + 1;
          distances[k] = whole_clip_distance(candidates[k], others_bound.get());
          others_bound.lower_to(distances[k]);
        });
      }
      const auto least = least_from(distances, 1);
      const size_t k = least.first;
      float distance = least.second;
      glm::vec2 direction = candidates[k];
      if (step_of[k] >= 0 && distance < share * distances[0]) {
        // The two beside it, at once, each giving up past the best move so far.
        std::array<glm::vec2, 2> beside;
        std::array<float, 2> beside_distance;
        for (int i = 0; i < 2; ++i) beside[i] = step_direction((step_of[k] + 2 * i - 1 + kStepDirections) % kStepDirections);
        run_claimed(2, workers, [&](int i) { beside_distance[i] = whole_clip_distance(beside[i], distance); });
        for (int i = 0; i < 2; ++i)
          if (beside_distance[i] < distance) {
            distance = beside_distance[i];
            direction = beside[i];
          }
      }
      if (!(distance < share * distances[0]) && std::isfinite(distances[0])) {
        distance = distances[0];
        direction = candidates[0];
      }
      const bool found = std::isfinite(distance);
      const glm::vec2 offset = found ? distance * direction : glm::vec2(0.0f);
      for (int t = 0; t < T; ++t) {
        // Nothing clears within 3 m: the local steps go on from where they were.
        shift[mover][t] = found ? (mover == 1 ? 0.5f : 1.0f) * offset : stepped_mover[t];
        if (mover == 1) shift[0][t] = found ? -0.5f * offset : stepped_first[t];
      }
    };
    auto step_aside = [&](const std::vector<float>& depth, const std::vector<glm::vec2>& normal) {
      // Each stretch of contact gets one direction for all its frames:
      // someone walking through another steps to one side for the whole
      // encounter (pushed back before it and forward after it, smoothing
      // would cancel the two). Each frame then moves along it as far as it
      // needs.
      std::vector<std::pair<int, int>> stretches;
      for (int first = 0; first < T;) {
        if (depth[first] <= 0.0f) {
          ++first;
          continue;
        }
        int end = first;
        while (end < T && depth[end] > 0.0f) ++end;
        stretches.emplace_back(first, end);
        first = end;
      }
      std::vector<glm::vec2> step(static_cast<size_t>(T), glm::vec2(0.0f));
      // One stretch after another, each searched on all the threads: most
      // calls have one or two stretches, of very unequal lengths.
      for (const auto& stretch : stretches) {
        const int first = stretch.first, end = stretch.second;
        // Directions are compared on a few of the stretch's frames: its
        // deepest and up to kSampledFrames spread over it.
        std::vector<int> sampled;
        const int stride = std::max(1, (end - first) / kSampledFrames);
        for (int t = first; t < end; t += stride) sampled.push_back(t);
        sampled.push_back(static_cast<int>(std::max_element(depth.begin() + first, depth.begin() + end) - depth.begin()));
        // Every direction's search starts where the mover stands (r = 0). There a
        // frame of the stretch, in contact, is as deep as `depth` says: the
        // contacts' deepest, measured for the same pairs already.
        auto at = [&](int t, float r, const glm::vec2& direction) {
          return r == 0.0f ? depth[t] : depth_at(t, r * direction);
        };
        auto longest_move = [&](const glm::vec2& direction, float farthest) {
          float longest = 0.0f;
          for (size_t i = 0; i < sampled.size() && longest <= farthest; ++i)
            longest = std::max(longest, clearing_distance(1, [&](int, float r) { return at(sampled[i], r, direction); }, farthest));
          return longest;
        };
        // The same, with 3 m for `farthest`, a frame a thread.
        auto longest_move_on_threads = [&](const glm::vec2& direction) {
          std::vector<float> each(sampled.size());
          run_claimed(static_cast<int>(sampled.size()), workers, [&](int i) {
            each[i] = clearing_distance(1, [&](int, float r) { return at(sampled[i], r, direction); });
          });
          return *std::max_element(each.begin(), each.end());
        };
        // The contacts' own direction keeps how the people stood (side by
        // side stays side by side): away from each other, or, head-on, where
        // the pushes cancel, perpendicular to the first. Another direction
        // is taken only where it needs less than kOwnDirectionShare of that
        // move: the own one runs into someone else.
        glm::vec2 pushed(0.0f);
        float total_depth = 0.0f;
        for (int t = first; t < end; ++t) {
          pushed += normal[t];
          total_depth += depth[t];
        }
        glm::vec2 own(0.0f);
        if (glm::length(pushed) >= 0.1f * total_depth) own = glm::normalize(pushed);
        else if (glm::length(normal[first]) > 1e-6f) own = glm::normalize(glm::vec2(-normal[first].y, normal[first].x));
        // No direction clears a frame with less than its depth (a move of r
        // changes a gap by at most r): when the own one needs little more,
        // no other can beat it and the search is skipped.
        float least_possible = 0.0f;
        for (int t : sampled) least_possible = std::max(least_possible, depth[t]);
        // The own direction (longest[0]) first, then the step directions
        // (1 on) a thread each, giving up past kOwnDirectionShare of the own
        // move or past the shortest of theirs so far.
        const float inf = std::numeric_limits<float>::infinity();
        std::vector<float> longest(kStepDirections + 1, inf);
        if (own != glm::vec2(0.0f)) longest[0] = longest_move_on_threads(own);
        const bool others_lose = !(kOwnDirectionShare * longest[0] > least_possible);
        if (!others_lose) {
          SharedBound other_bound(kOwnDirectionShare * longest[0]);
          // (A finite move is at least the deepest sampled depth plus the
          // search's margin, so the bound never falls to least_possible.)
          run_claimed(kStepDirections, workers, [&](int i) {
            longest[i + 1] = longest_move(step_direction(i), other_bound.get());
            other_bound.lower_to(longest[i + 1]);
          });
        }
        float best = longest[0];
        glm::vec2 best_direction = own;
        const auto other = least_from(longest, 1);
        if (!others_lose && other.second < kOwnDirectionShare * longest[0]) {
          best = other.second;
          best_direction = step_direction(static_cast<int>(other.first) - 1);
        }
        run_claimed(end - first, workers, [&](int i) {
          const int t = first + i;
          const float distance = std::isfinite(best) ? clearing_distance(1, [&](int, float r) { return at(t, r, best_direction); })
                                                     : std::numeric_limits<float>::infinity();
          // Nothing clears within reach: push out along the contacts' directions.
          if (std::isfinite(distance)) step[t] = distance * best_direction;
          else if (glm::length(normal[t]) > 1e-6f) step[t] = depth[t] * glm::normalize(normal[t]);
        });
      }
      const auto smooth = smoothed(widened(step, static_cast<int>(std::ceil(2.0f * sigma_frames))), sigma_frames);
      // The first two share each move; a later mover takes all of it.
      const float own_share = mover == 1 ? 0.5f : 1.0f;
      for (int t = 0; t < T; ++t) {
        shift[mover][t] += own_share * smooth[t];
        if (mover == 1) shift[0][t] -= 0.5f * smooth[t];
      }
    };
    bool placed = false;
    std::vector<std::vector<Contact>> contacts(pairs.size(), std::vector<Contact>(static_cast<size_t>(T)));
    for (int iteration = 0; iteration <= o.max_iterations; ++iteration) {
      // Each pair's contacts over all frames, for the current shifts, on several threads.
      run_claimed(static_cast<int>(pairs.size()) * items_per_pair, workers, [&](int item) {
        const int index = item / items_per_pair, first = (item % items_per_pair) * kFramesPerItem;
        for (int t = first; t < std::min(T, first + kFramesPerItem); ++t)
          contacts[index][t] = contact_at(pairs[index], t, glm::vec2(0.0f));
      });
      std::vector<float> depth(static_cast<size_t>(T), 0.0f);
      std::vector<float> deepest(static_cast<size_t>(T), -std::numeric_limits<float>::infinity());  // depth_at(t, 0)
      std::vector<glm::vec2> normal(static_cast<size_t>(T), glm::vec2(0.0f));  // depth-weighted push directions
      for (size_t index = 0; index < pairs.size(); ++index)
        for (int t = 0; t < T; ++t) {
          const Contact& c = contacts[index][t];
          depth[t] = std::max(depth[t], c.depth);
          deepest[t] = std::max(deepest[t], c.depth);
          if (c.depth > 0.0f) normal[t] += c.depth * c.push;
        }
      report.iterations = std::max(report.iterations, iteration);
      // People closer than the clearance are pushed on, not only those who overlap.
      placed = *std::max_element(depth.begin(), depth.end()) <= o.tolerance_m;
      if (placed || iteration == o.max_iterations) break;
      const int frames_in_contact = static_cast<int>(std::count_if(depth.begin(), depth.end(), [](float d) { return d > 0.0f; }));
      if (iteration == kLocalIterations || (iteration == 0 && 2 * frames_in_contact >= T))
        move_as_a_whole(iteration == 0, depth, normal, deepest);
      else
        step_aside(depth, normal);
    }
    // The last contacts found are the final ones: the loop ends before moving anyone again.
    for (size_t index = 0; index < pairs.size(); ++index)
      for (const Contact& c : contacts[index])
        report.overlap_after_m = std::max(report.overlap_after_m, static_cast<double>(c.depth - pairs[index].clearance));
    report.converged = report.converged && placed;
  }

  for (int k = 0; k < N; ++k)
    for (int t = 0; t < T; ++t) {
      const glm::vec3 s(shift[k][t].x, 0.0f, shift[k][t].y);
      report.largest_shift_m = std::max(report.largest_shift_m, static_cast<double>(glm::length(s)));
      for (auto& joint : scene.agents[k].joints.frames[t]) joint += s;
    }
  return report;
}

}  // namespace umf
