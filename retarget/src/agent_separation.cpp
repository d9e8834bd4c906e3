#include "umf/retarget/agent_separation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <thread>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "umf/retarget/body_capsules.h"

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

// The trunk bones of one pose as segments, with a bounding sphere each.
struct TrunkSegments {
  std::array<glm::vec3, kTrunkBones.size()> start, end, centre;
  std::array<float, kTrunkBones.size()> bound;  // half length + capsule radius
};

TrunkSegments trunk_segments(const JointPositions& p) {
  TrunkSegments s;
  for (size_t i = 0; i < kTrunkBones.size(); ++i) {
    s.start[i] = bone_start(p, kTrunkBones[i]);
    s.end[i] = p[kTrunkBones[i]];
    s.centre[i] = 0.5f * (s.start[i] + s.end[i]);
    s.bound[i] = 0.5f * glm::length(s.end[i] - s.start[i]) + bone_radius(kTrunkBones[i]);
  }
  return s;
}

struct Contact {
  float depth = 0.0f;  // radii + clearance - distance; <= 0 when apart
  glm::vec2 push{0.0f};  // horizontal unit direction from a to b, zero when undetermined
};

// The deepest trunk contact between poses a and b, each shifted horizontally.
// Bone pairs whose bounding spheres are apart by more than the clearance are
// skipped: they cannot be the deepest contact of two touching bodies.
Contact deepest_contact(const TrunkSegments& a, glm::vec2 shift_a, const TrunkSegments& b, glm::vec2 shift_b,
                        float clearance) {
  const glm::vec3 offset(shift_b.x - shift_a.x, 0.0f, shift_b.y - shift_a.y);  // b relative to a
  Contact best;
  best.depth = -1e9f;
  glm::vec3 from{0.0f}, to{0.0f};
  for (size_t i = 0; i < kTrunkBones.size(); ++i)
    for (size_t j = 0; j < kTrunkBones.size(); ++j) {
      const glm::vec3 gap = b.centre[j] + offset - a.centre[i];
      const float reach = a.bound[i] + b.bound[j] + clearance;
      if (glm::dot(gap, gap) > reach * reach) continue;
      auto c = closest_points(a.start[i], a.end[i], b.start[j] + offset, b.end[j] + offset);
      float depth = bone_radius(kTrunkBones[i]) + bone_radius(kTrunkBones[j]) + clearance - c.distance;
      if (depth > best.depth) {
        best.depth = depth;
        from = c.on_p;
        to = c.on_q;
      }
    }
  glm::vec2 d(to.x - from.x, to.z - from.z);
  if (best.depth <= 0.0f) return best;
  if (glm::length(d) < 1e-3f) {
    // Centred on each other: fall back to the pelvises.
    const glm::vec3 pelvis_gap = b.start[0] + offset - a.start[0];
    d = glm::vec2(pelvis_gap.x, pelvis_gap.z);
  }
  if (glm::length(d) >= 1e-3f) best.push = glm::normalize(d);
  return best;
}

// Horizontal reach of a pose's trunk capsules around its pelvis, for quick rejection.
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

}  // namespace

double trunk_overlap(const JointPositions& a, const JointPositions& b) {
  return std::max(0.0f, deepest_contact(trunk_segments(a), glm::vec2(0.0f), trunk_segments(b), glm::vec2(0.0f), 0.0f).depth);
}

double trunk_gap(const JointPositions& a, const JointPositions& b) {
  const TrunkSegments sa = trunk_segments(a), sb = trunk_segments(b);
  float gap = std::numeric_limits<float>::infinity();
  for (size_t i = 0; i < kTrunkBones.size(); ++i)
    for (size_t j = 0; j < kTrunkBones.size(); ++j) {
      // The bounding spheres bound the gap from below: skip pairs that cannot be closer.
      if (glm::length(sb.centre[j] - sa.centre[i]) - sa.bound[i] - sb.bound[j] >= gap) continue;
      gap = std::min(gap, closest_points(sa.start[i], sa.end[i], sb.start[j], sb.end[j]).distance -
                              bone_radius(kTrunkBones[i]) - bone_radius(kTrunkBones[j]));
    }
  return gap;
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

  auto pose = [&](int k, int t) -> const JointPositions& { return scene.agents[k].joints.frames[t]; };
  struct Pair {
    int a, b;
    float clearance, share_a;
  };
  std::vector<Pair> pairs;
  for (int a = 0; a < N; ++a)
    for (int b = a + 1; b < N; ++b) {
      // The first two share the push; a later agent b takes all of it.
      const bool later = b >= 2;
      pairs.push_back({a, b, later ? std::max(o.clearance_m, o.later_agent_clearance_m) : o.clearance_m,
                       later ? 0.0f : 0.5f});
    }
  // Each pair's contacts over all frames, for the current shifts.
  std::vector<std::vector<Contact>> pair_contacts(pairs.size(), std::vector<Contact>(static_cast<size_t>(T)));
  auto find_contacts = [&](size_t index) {
    const Pair& pair = pairs[index];
    const int a = pair.a, b = pair.b;
    std::vector<Contact>& contacts = pair_contacts[index];
    for (int t = 0; t < T; ++t) {
      contacts[t] = Contact{};
      glm::vec2 pa = glm::vec2(pose(a, t)[0].x, pose(a, t)[0].z) + shift[a][t];
      glm::vec2 pb = glm::vec2(pose(b, t)[0].x, pose(b, t)[0].z) + shift[b][t];
      if (glm::length(pb - pa) > reach[a][t] + reach[b][t] + pair.clearance) continue;
      contacts[t] = deepest_contact(segments[a][t], shift[a][t], segments[b][t], shift[b][t], pair.clearance);
    }
  };
  // The pairs are independent within an iteration: their contacts are found
  // on several threads (most of the time of a crowd), then applied in pair
  // order on this one, so the result does not depend on the thread count.
  const int hardware = static_cast<int>(std::thread::hardware_concurrency());
  const int workers = std::clamp(o.threads > 0 ? o.threads : hardware, 1, static_cast<int>(pairs.size()));
  auto find_all_contacts = [&]() {
    auto stripe = [&](int worker) {
      for (size_t index = static_cast<size_t>(worker); index < pairs.size(); index += static_cast<size_t>(workers))
        find_contacts(index);
    };
    std::vector<std::thread> helpers;
    for (int worker = 1; worker < workers; ++worker) helpers.emplace_back(stripe, worker);
    stripe(0);
    for (auto& helper : helpers) helper.join();
  };

  for (int iteration = 0; iteration <= o.max_iterations; ++iteration) {
    std::vector<std::vector<glm::vec2>> push(static_cast<size_t>(N), std::vector<glm::vec2>(static_cast<size_t>(T), glm::vec2(0.0f)));
    double worst_overlap = 0.0, worst_intrusion = 0.0;  // into the bodies, and into the clearance
    find_all_contacts();
    for (size_t index = 0; index < pairs.size(); ++index) {
      const int a = pairs[index].a, b = pairs[index].b;
      const float share_a = pairs[index].share_a;
      const std::vector<Contact>& contacts = pair_contacts[index];
      for (int t = 0; t < T; ++t) {
        worst_intrusion = std::max(worst_intrusion, static_cast<double>(contacts[t].depth));
        worst_overlap = std::max(worst_overlap, static_cast<double>(contacts[t].depth - pairs[index].clearance));
      }
      // One direction per stretch of contact: someone walking through
      // another is pushed to one side for the whole encounter, not back
      // before it and forward after it (which smoothing would cancel).
      for (int first = 0; first < T;) {
        if (contacts[first].depth <= 0.0f) {
          ++first;
          continue;
        }
        int end = first;
        glm::vec2 sum(0.0f);
        while (end < T && contacts[end].depth > 0.0f) sum += contacts[end++].push;
        glm::vec2 dir = sum;
        if (glm::length(dir) < 0.1f) {
          // Head-on: directions cancel. Step aside, perpendicular to the first contact's direction.
          const glm::vec2 along = contacts[first].push;
          dir = glm::vec2(-along.y, along.x);
        }
        if (glm::length(dir) < 1e-3f) {
          // Coincident bodies: a fixed direction per pair keeps the result deterministic.
          const float angle = 2.399963f * static_cast<float>(a * N + b);  // golden angle
          dir = glm::vec2(std::cos(angle), std::sin(angle));
        }
        dir = glm::normalize(dir);
        for (int t = first; t < end; ++t) {
          push[a][t] -= share_a * contacts[t].depth * dir;
          push[b][t] += (1.0f - share_a) * contacts[t].depth * dir;
        }
        first = end;
      }
    }
    if (iteration == 0) report.overlap_before_m = worst_overlap;
    report.overlap_after_m = worst_overlap;
    report.iterations = iteration;
    // People closer than the clearance are pushed on, not only those who overlap.
    report.converged = worst_intrusion <= o.tolerance_m;
    if (report.converged || iteration == o.max_iterations) break;
    for (int k = 0; k < N; ++k) {
      auto smooth = smoothed(widened(push[k], static_cast<int>(std::ceil(2.0f * sigma_frames))), sigma_frames);
      for (int t = 0; t < T; ++t) shift[k][t] += smooth[t];
    }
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
