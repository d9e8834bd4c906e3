// The single-person action library: one builder per action, each drawing its
// own speed, amplitude, handedness and timing, and naming them in its phrases.
#include <algorithm>
#include <cmath>
#include <map>

#include <glm/geometric.hpp>

#include "choreography_detail.h"
#include "umf/core/error.h"

namespace umf::choreo {
namespace {

constexpr float kGravity = 9.81f;

struct Key {
  float time;
  Pose pose;
};

// Eased interpolation between key poses; holds the first and last outside.
Pose keyed(const std::vector<Key>& keys, float t) {
  if (t <= keys.front().time) return keys.front().pose;
  for (size_t i = 1; i < keys.size(); ++i)
    if (t < keys[i].time)
      return blend(keys[i - 1].pose, keys[i].pose,
                   ease_in_out((t - keys[i - 1].time) / std::max(1e-4f, keys[i].time - keys[i - 1].time)));
  return keys.back().pose;
}

std::string side_word(int limb) { return limb == kLeft ? "left" : "right"; }
int parse_limb(const std::string& side, Rng& rng) {
  if (side == "left") return kLeft;
  if (side == "right") return kRight;
  return rng.chance(0.5f) ? kLeft : kRight;
}

std::string speed_adverb(float speed, float slow, float fast) {
  if (speed < slow) return " slowly";
  if (speed > fast) return " quickly";
  return "";
}

// A gait action: activity ramps in and out so it starts and ends standing.
Action gait_action(const Body& body, const GaitParams& gait, std::function<glm::vec3(float)> velocity,
                   std::function<float(float)> yaw_rate, float duration, float ramp, bool yaw_follows_activity = false) {
  auto activity = [duration, ramp](float t) {
    return std::min(ease_in_out(t / ramp), ease_in_out((duration - t) / ramp));
  };
  // A curving walk turns in proportion to its speed, so its radius stays fixed.
  std::function<float(float)> yaw = yaw_rate;
  if (yaw_follows_activity) yaw = [yaw_rate, activity](float t) { return activity(t) * yaw_rate(t); };
  auto path = std::make_shared<const BodyPath>([velocity, activity](float t) { return activity(t) * velocity(t); },
                                               yaw, -1.0f, duration + 2.0f);
  Action a;
  a.duration = duration;
  a.pose = gait_controller(body, gait, path, activity);
  return a;
}

// Yaw rate of a smooth turn by `angle` over [0, d].
std::function<float(float)> turn_profile(float angle, float d) {
  return [angle, d](float t) { return t < 0 || t > d ? 0.0f : angle / d * (1.0f - std::cos(2.0f * kPi * t / d)); };
}

Action walk_like(const std::string& name, const Body& body, Rng& rng, const std::string& side) {
  GaitParams g;
  Action a;
  if (name == "jog") {
    float s = rng.uniform(1.8f, 2.6f);
    g.period = rng.uniform(0.7f, 0.8f), g.stance = 0.44f, g.step_height = 0.11f, g.bob = 0.025f, g.crouch = 0.04f;
    g.lean = 0.12f, g.elbow_bend = 0.85f, g.arm_swing = 0.16f;
    float d = rng.uniform(2.5f, 5.0f);
    a = gait_action(body, g, [s](float) { return glm::vec3(0, 0, s); }, [](float) { return 0.0f; }, d, 0.8f);
    a.phrases = {"jogs forward", "jogs ahead" + speed_adverb(s, 2.0f, 2.4f), "runs slowly forward",
                 "does a light jog forward", "jogs straight ahead", "goes for a jog", "jogs along at an easy pace"};
  } else if (name == "run") {
    float s = rng.uniform(3.0f, 4.0f);
    g.period = rng.uniform(0.62f, 0.7f), g.stance = 0.36f, g.step_height = 0.14f, g.bob = 0.035f, g.crouch = 0.06f;
    g.lean = 0.22f, g.elbow_bend = 0.95f, g.arm_swing = 0.2f;
    float d = rng.uniform(2.5f, 4.5f);
    a = gait_action(body, g, [s](float) { return glm::vec3(0, 0, s); }, [](float) { return 0.0f; }, d, 1.0f);
    a.phrases = {"runs forward", s > 3.6f ? "sprints forward" : "runs ahead", "runs forward quickly",
                 "breaks into a run", "runs straight ahead", "dashes forward", "races ahead"};
  } else if (name == "walk backwards") {
    float s = rng.uniform(0.5f, 1.0f);
    g.period = rng.uniform(1.05f, 1.25f), g.lean = -0.04f, g.arm_swing = 0.12f, g.step_height = 0.06f;
    float d = rng.uniform(2.5f, 5.0f);
    a = gait_action(body, g, [s](float) { return glm::vec3(0, 0, -s); }, [](float) { return 0.0f; }, d, 0.7f);
    std::string adv = speed_adverb(s, 0.65f, 0.9f);
    a.phrases = {"walks backwards" + adv, "steps backwards" + adv, "walks backward", "moves backwards a few steps",
                 "backs up" + adv, "backs away" + adv, "retreats a few steps backwards", "walks in reverse"};
  } else if (name == "sidestep") {
    int limb = parse_limb(side, rng);
    float s = rng.uniform(0.3f, 0.55f);
    g.period = rng.uniform(0.9f, 1.1f), g.stance = 0.6f, g.stance_width = 0.05f, g.arm_swing = 0.04f, g.step_height = 0.05f;
    float d = rng.uniform(2.0f, 4.0f);
    float vx = side_sign(limb) * s;
    a = gait_action(body, g, [vx](float) { return glm::vec3(vx, 0, 0); }, [](float) { return 0.0f; }, d, 0.6f);
    a.side = side_word(limb);
    a.phrases = {"sidesteps to the " + a.side, "steps sideways to the " + a.side, "shuffles to the " + a.side,
                 "moves to the " + a.side + " with side steps", "side-steps a few times to the " + a.side};
  } else if (name == "turn" || name == "spin") {
    int limb = parse_limb(side, rng);
    bool spin = name == "spin";
    float angle = spin ? 2.0f * kPi : (rng.chance(0.55f) ? kPi : 0.5f * kPi);
    float d = spin ? rng.uniform(1.2f, 2.0f) : rng.uniform(1.4f, 2.4f) * angle / kPi + 0.6f;
    g.period = spin ? 0.55f : 0.9f, g.stance = 0.58f, g.step_height = 0.05f, g.arm_swing = 0.03f;
    float signed_angle = side_sign(limb) * angle;
    a = gait_action(body, g, [](float) { return glm::vec3(0.0f); }, turn_profile(signed_angle, d), d, 0.3f);
    a.side = side_word(limb);
    if (spin) {
      auto base = a.pose;
      a.pose = [base, d](float t) {
        Pose p = base(t);
        float w = envelope(t, 0.0f, 0.3f, d, 0.3f);
        for (int i = 0; i < 2; ++i) p.arm[i].wrist = arc_mix(p.arm[i].wrist, glm::vec3(0.5f, -0.2f, 0.1f), w);
        return p;
      };
      a.phrases = {"spins around to the " + a.side, "turns around in a full circle", "does a full spin to the " + a.side,
                   "spins in place", "twirls around once"};
    } else if (angle > 2.0f) {
      a.phrases = {"turns around", "turns around to the " + a.side, "makes a half turn to the " + a.side,
                   "turns to face the opposite direction"};
    } else {
      a.phrases = {"turns to the " + a.side, "turns " + a.side, "makes a quarter turn to the " + a.side,
                   "turns ninety degrees to the " + a.side};
    }
  } else if (name == "crawl") {
    float s = rng.uniform(0.25f, 0.45f);
    g.period = rng.uniform(1.4f, 1.8f), g.stance = 0.72f, g.step_height = 0.04f, g.crawl = true;
    float d = rng.uniform(3.0f, 5.0f);
    const float down = 1.1f, total = d + 2.0f * down;
    Action crawl = gait_action(body, g, [s](float) { return glm::vec3(0, 0, s); }, [](float) { return 0.0f; }, d, 0.8f);
    Pose stand = stand_pose(body);
    auto gait = crawl.pose;
    a.duration = total;
    a.pose = [gait, stand, down, total](float t) {
      // Getting down and back up: blend the standing pose with the crawl,
      // lifting the feet mid-way so the toes clear the ground as they flip.
      float w = std::min(ease_in_out(t / down), ease_in_out((total - t) / down));
      Pose p = blend(stand, gait(t - down), w);
      for (int i = 0; i < 2; ++i) p.leg[i].ankle.y += 0.13f * std::sin(kPi * w);
      return p;
    };
    a.phrases = {"crawls forward on hands and knees", "gets down and crawls forward", "crawls on all fours",
                 "drops to the floor and crawls ahead" + speed_adverb(s, 0.3f, 0.4f), "creeps forward on hands and knees"};
  } else if (name == "stumble") {
    float s = rng.uniform(1.0f, 1.3f), trip = rng.uniform(1.2f, 1.8f);
    g.period = 1.05f;
    float d = trip + rng.uniform(1.8f, 2.6f);
    auto bump = [trip](float t) { return envelope(t, trip, 0.2f, trip + 0.9f, 0.6f); };
    Action base = gait_action(body, g, [s, bump](float t) { return glm::vec3(0, 0, s * (1.0f + 0.6f * bump(t))); },
                              [](float) { return 0.0f; }, d, 0.8f);
    auto gait = base.pose;
    a.duration = d;
    a.pose = [gait, bump](float t) {
      Pose p = gait(t);
      float b = bump(t);
      p.spine.x += 0.45f * b;
      p.pelvis_tilt.x += 0.15f * b;
      p.neck.x -= 0.3f * b;
      for (int i = 0; i < 2; ++i) p.arm[i].wrist = arc_mix(p.arm[i].wrist, glm::vec3(0.35f, -0.05f, 0.3f), b);
      return p;
    };
    a.phrases = {"stumbles forward", "trips and catches their balance", "walks and stumbles, almost falling",
                 "loses balance while walking and recovers", "trips over something while walking"};
  } else {
    // walk: straight or on a gentle curve
    float s = rng.uniform(0.8f, 1.6f);
    float curve = rng.chance(0.3f) ? (rng.chance(0.5f) ? 1.0f : -1.0f) * rng.uniform(0.25f, 0.5f) : 0.0f;
    g.period = std::clamp(1.25f - 0.3f * (s - 1.0f), 0.9f, 1.3f);
    g.arm_swing = 0.12f + 0.1f * s;
    float d = rng.uniform(2.5f, 6.0f);
    a = gait_action(body, g, [s](float) { return glm::vec3(0, 0, s); }, [curve](float) { return curve; }, d, 0.8f, true);
    std::string adv = speed_adverb(s, 1.0f, 1.35f);
    if (curve != 0.0f) {
      std::string dir = curve > 0 ? "left" : "right";
      a.side = dir;
      a.phrases = {"walks forward" + adv + ", curving to the " + dir, "walks in a curve to the " + dir,
                   "walks" + adv + " along an arc to the " + dir, "walks ahead and veers to the " + dir,
                   "walks forward and bears " + dir};
    } else {
      a.phrases = {"walks forward" + adv, "walks" + adv + " straight ahead", "takes a few steps forward",
                   s < 1.0f ? "strolls forward" : "walks ahead", "walks forward in a straight line",
                   s < 1.0f ? "ambles forward" : "walks briskly ahead", "goes for a walk", "heads forward on foot",
                   "paces forward"};
    }
  }
  a.name = name;
  return a;
}

// Jumps (both feet) and hops (one foot): crouch, ballistic flight, absorb.
Action jump_like(const std::string& name, const Body& body, Rng& rng, const std::string& side) {
  const bool hop = name == "hop on one leg";
  const bool forward = name == "jump forward" || (hop && rng.chance(0.5f));
  const int limb = parse_limb(side, rng);
  const int count = hop ? rng.integer(2, 5) : (forward ? rng.integer(1, 2) : rng.integer(1, 3));
  const float height = hop ? rng.uniform(0.07f, 0.13f) : rng.uniform(0.15f, 0.32f);
  const float distance = forward ? (hop ? rng.uniform(0.15f, 0.35f) : rng.uniform(0.35f, 0.8f)) : 0.0f;
  const float flight = 2.0f * std::sqrt(2.0f * height / kGravity);
  const float crouch_time = hop ? 0.28f : rng.uniform(0.35f, 0.5f), land_time = hop ? 0.25f : 0.4f;
  const float depth = hop ? 0.07f : rng.uniform(0.12f, 0.2f);
  const float cycle = crouch_time + flight + land_time;
  const float lead = 0.5f, duration = lead + count * cycle + 0.6f;
  Pose stand = stand_pose(body);
  if (hop) stand.pelvis.x = side_sign(limb) * 0.7f * body.foot_half_width;
  const int free_leg = 1 - limb;
  auto pose = [=](float t) {
    Pose p = stand;
    float lifted = hop ? envelope(t, 0.0f, lead, duration, 0.5f) : 0.0f;
    float tc = t - lead;
    int k = static_cast<int>(std::floor(tc / cycle));
    float u = tc - k * cycle;
    float rise = 0.0f;      // pelvis above standing during flight
    float dip = 0.0f;       // crouch before take-off and after landing
    bool airborne = false;
    if (tc >= 0.0f && k < count) {
      if (u < crouch_time) {
        dip = std::sin(kPi * u / crouch_time);
      } else if (u < crouch_time + flight) {
        float tau = u - crouch_time, v = kGravity * flight * 0.5f;
        rise = v * tau - 0.5f * kGravity * tau * tau;
        airborne = true;
      } else {
        dip = std::sin(kPi * (u - crouch_time - flight) / land_time) * 0.8f;
      }
    }
    p.pelvis.y -= depth * dip;
    p.pelvis.y += rise;
    p.pelvis_tilt.x = 0.25f * dip;
    p.spine.x = 0.2f * dip;
    for (int i = 0; i < 2; ++i) {
      LegPose& leg = p.leg[i];
      bool bearing = !(hop && i == free_leg);
      if (bearing) {
        float tuck = airborne ? 0.08f * std::sin(kPi * (u - crouch_time) / flight) : 0.0f;
        leg.ankle.y += rise + tuck;
        leg.planted = airborne ? 0.0f : 1.0f;
        leg.foot_pitch = airborne ? 0.4f * smoothstep(rise / 0.06f) : 0.0f;
      } else {
        leg.ankle = glm::mix(leg.ankle, glm::vec3(leg.ankle.x, 0.32f + rise, -0.22f), lifted);
        leg.ankle.y = std::max(leg.ankle.y, body.ankle_height);
        leg.planted = lifted > 0.01f ? 0.0f : 1.0f;
        leg.foot_pitch = 0.6f * lifted;
      }
    }
    // Arms swing back in the crouch and up in the flight.
    float up = airborne ? std::sin(kPi * (u - crouch_time) / flight) : 0.0f;
    for (int i = 0; i < 2; ++i) {
      p.arm[i].wrist = hanging_wrist(body) + glm::vec3(0.0f, 0.25f * up, -0.25f * dip + 0.35f * up);
      if (hop) p.arm[i].wrist = arc_mix(p.arm[i].wrist, glm::vec3(0.4f, -0.25f, 0.15f), lifted);
    }
    p.free_velocity = airborne ? glm::vec3(0, 0, distance / flight) : glm::vec3(0.0f);
    return p;
  };
  Action a;
  a.name = name;
  a.duration = duration;
  a.pose = pose;
  std::string times = count == 1 ? "once" : count == 2 ? "twice" : std::to_string(count) + " times";
  if (hop) {
    a.side = side_word(limb);
    std::string dir = forward ? " forward" : " in place";
    a.phrases = {"hops on the " + a.side + " leg" + dir, "hops on one foot, the " + a.side + " one",
                 "jumps on the " + a.side + " foot " + times, "lifts the " + side_word(free_leg) + " foot and hops on the " +
                                                                   a.side + " leg",
                 "hops on one leg, the " + a.side};
  } else if (forward) {
    a.phrases = {"jumps forward", "leaps forward with both feet", "jumps forward " + times, "hops forward with both feet",
                 "bounds forward", "does a long jump forward"};
  } else {
    a.phrases = {"jumps in place", "jumps up and down " + times, "jumps straight up", "jumps on the spot " + times,
                 "leaps into the air", "springs up into the air " + times, "bounces up and down on both feet"};
  }
  return a;
}

Action upper_body_action(const std::string& name, const Body& body, Rng& rng, const std::string& side) {
  Pose stand = stand_pose(body);
  Action a;
  a.name = name;
  const int limb = parse_limb(side, rng);
  if (name == "clap") {
    float f = rng.uniform(1.8f, 3.0f), hold = rng.uniform(1.5f, 3.0f);
    bool overhead = rng.chance(0.25f);
    float d = hold + 1.0f;
    float inward = body.shoulder_half_width;
    a.duration = d;
    a.pose = [=](float t) {
      Pose p = stand;
      float w = envelope(t, 0.0f, 0.5f, d, 0.5f);
      float gap = 0.03f + 0.22f * (0.5f + 0.5f * std::cos(2.0f * kPi * f * std::max(0.0f, t - 0.5f)));
      glm::vec3 target = overhead ? glm::vec3(-(inward - gap * 0.5f), 0.4f, 0.12f) : glm::vec3(-(inward - gap * 0.5f), -0.22f, 0.33f);
      for (int i = 0; i < 2; ++i) {
        p.arm[i].wrist = arc_mix(p.arm[i].wrist, target, w);
        p.arm[i].pole = glm::mix(p.arm[i].pole, glm::vec3(0.6f, -0.5f, -1.0f), w);
      }
      return p;
    };
    a.side = "both";
    a.phrases = overhead ? std::vector<std::string>{"claps the hands above the head", "claps overhead", "raises both hands and claps above the head"}
                         : std::vector<std::string>{"claps the hands", "claps a few times", "applauds", "claps both hands together",
                                                    "gives a round of applause"};
  } else if (name == "point") {
    int dir = rng.integer(0, 2);  // forward, to its side, up
    float hold = rng.uniform(1.0f, 2.2f), d = hold + 1.0f;
    glm::vec3 target = dir == 0 ? glm::vec3(-0.05f, 0.08f, 0.93f * body.arm)
                                : dir == 1 ? glm::vec3(0.92f * body.arm, 0.08f, 0.15f) : glm::vec3(0.1f, 0.9f * body.arm, 0.25f);
    glm::vec3 look = dir == 0 ? glm::vec3(0, 0, 1) : dir == 1 ? glm::vec3(side_sign(limb), 0, 0.3f) : glm::vec3(0, 1, 1);
    a.duration = d;
    a.pose = [=](float t) {
      Pose p = stand;
      float w = envelope(t, 0.0f, 0.45f, d, 0.5f);
      p.arm[limb].wrist = arc_mix(p.arm[limb].wrist, target, w);
      p.arm[limb].pole = glm::mix(p.arm[limb].pole, glm::vec3(0.3f, -0.5f, -1.0f), w);
      p.neck = w * look_at_angles(look);
      return p;
    };
    a.side = side_word(limb);
    std::string where = dir == 0 ? "forward" : dir == 1 ? "to the " + a.side : "up";
    a.phrases = {"points " + where + " with the " + a.side + " hand", "raises the " + a.side + " arm and points " + where,
                 "points " + where + " with the " + a.side + " arm", "uses the " + a.side + " hand to point " + where,
                 "gestures " + where + " with the " + a.side + " hand"};
  } else if (name == "raise arms" || name == "stretch") {
    bool stretch = name == "stretch";
    int mask = stretch ? 3 : (rng.chance(0.5f) ? 3 : (limb == kLeft ? 1 : 2));
    int style = stretch ? rng.integer(0, 2) : 0;  // 0 overhead and lean, 1 arms wide and twist, 2 overhead and arch back
    float hold = rng.uniform(1.2f, 2.5f), d = hold + 1.2f;
    float lean = rng.uniform(0.15f, 0.3f);
    a.duration = d;
    a.pose = [=](float t) {
      Pose p = stand;
      float w = envelope(t, 0.0f, 0.6f, d, 0.6f);
      glm::vec3 target = style == 1 ? glm::vec3(0.95f * body.arm, 0.05f, 0.0f) : glm::vec3(0.1f, 0.95f * body.arm, 0.04f);
      for (int i = 0; i < 2; ++i)
        if (mask & (1 << i)) {
          p.arm[i].wrist = arc_mix(p.arm[i].wrist, target, w);
          p.arm[i].pole = glm::mix(p.arm[i].pole, glm::vec3(0.5f, 0.0f, -1.0f), w);
          p.collar[i].z = 0.12f * w;
        }
      if (stretch) {
        float phase = std::clamp((t - 0.6f) / std::max(0.1f, hold), 0.0f, 1.0f);
        if (style == 0) p.spine.z = w * lean * std::sin(2.0f * kPi * phase);
        if (style == 1) p.spine.y = w * 2.0f * lean * std::sin(2.0f * kPi * phase);
        if (style == 2) p.spine.x = -w * lean, p.neck.x = -w * 0.3f;
      }
      return p;
    };
    if (stretch) {
      a.side = "both";
      a.phrases = style == 0 ? std::vector<std::string>{"stretches the arms above the head and leans to the left and right", "stretches", "reaches up high and stretches side to side"}
                  : style == 1 ? std::vector<std::string>{"stretches the arms out wide and twists the torso", "stretches", "spreads both arms and twists the upper body"}
                               : std::vector<std::string>{"stretches the arms up and arches the back", "stretches", "reaches overhead and leans back in a stretch"};
    } else {
      a.side = mask == 3 ? "both" : side_word(mask == 1 ? kLeft : kRight);
      std::string arms = mask == 3 ? "both arms" : "the " + a.side + " arm";
      std::string hands = mask == 3 ? "both hands" : "the " + a.side + " hand";
      a.phrases = {"raises " + arms + " above the head", "lifts " + arms + " up", "puts " + hands + " up in the air",
                   "raises " + arms + " and lowers " + (mask == 3 ? "them" : "it") + " again",
                   "holds " + arms + " up high", "reaches up with " + arms};
    }
  } else if (name == "punch") {
    bool both = rng.chance(0.35f);
    int count = rng.integer(1, 4) + (both ? 1 : 0);
    float period = rng.uniform(0.45f, 0.7f);
    float d = 0.6f + count * period + 0.5f;
    Pose guard = guard_pose(body);
    a.duration = d;
    a.pose = [=](float t) {
      float w = envelope(t, 0.0f, 0.5f, d, 0.5f);
      Pose p = blend(stand, guard, w);
      float tc = t - 0.6f;
      int k = static_cast<int>(std::floor(tc / period));
      if (tc >= 0 && k < count) {
        int arm = both ? ((k % 2 == 0) ? limb : 1 - limb) : limb;
        float u = (tc - k * period) / period;
        float ext = u < 0.3f ? ease_in_out(u / 0.3f) : 1.0f - ease_in_out((u - 0.3f) / 0.7f);
        p.arm[arm].wrist = arc_mix(p.arm[arm].wrist, glm::vec3(-0.12f, 0.04f, 0.95f * body.arm), ext);
        p.spine.y += -side_sign(arm) * 0.25f * ext;
        p.pelvis_tilt.y += -side_sign(arm) * 0.1f * ext;
      }
      return p;
    };
    a.side = both ? "both" : side_word(limb);
    if (both)
      a.phrases = {"punches with both fists", "throws punches with both hands", "boxes, punching left and right",
                   "throws a series of punches", "does a boxing combination"};
    else
      a.phrases = {"punches with the " + a.side + " fist", "throws a " + a.side + " punch",
                   "punches forward with the " + a.side + " hand", "jabs with the " + a.side + " arm",
                   "strikes forward with the " + a.side + " fist"};
  } else if (name == "throw") {
    float d = rng.uniform(2.2f, 3.0f);
    float release = 1.0f + rng.uniform(0.0f, 0.3f);
    a.duration = d;
    a.pose = [=](float t) {
      Pose p = stand;
      float wind = envelope(t, 0.2f, release - 0.2f, release + 0.05f, 0.2f);
      float follow = envelope(t, release - 0.05f, 0.15f, d - 0.1f, 0.8f);
      glm::vec3 back(0.22f, 0.22f, -0.3f), front(-0.1f, -0.2f, 0.45f);
      p.arm[limb].wrist = arc_mix(glm::mix(p.arm[limb].wrist, back, wind), front, follow);
      p.arm[limb].pole = glm::mix(p.arm[limb].pole, glm::vec3(0.8f, -0.5f, -0.2f), std::max(wind, follow));
      p.spine.y = side_sign(limb) * (0.35f * wind - 0.35f * follow);
      p.spine.x = 0.25f * follow - 0.05f * wind;
      p.arm[1 - limb].wrist = arc_mix(p.arm[1 - limb].wrist, glm::vec3(0.15f, -0.2f, 0.35f), wind);
      return p;
    };
    a.side = side_word(limb);
    a.phrases = {"throws something with the " + a.side + " hand", "throws a ball overhand with the " + a.side + " arm",
                 "winds up and throws with the " + a.side + " arm", "throws an object forward with the " + a.side + " hand",
                 "tosses something with the " + a.side + " hand", "hurls a ball with the " + a.side + " arm"};
  } else if (name == "look around") {
    int first = limb;
    float d = rng.uniform(2.5f, 4.0f), amount = rng.uniform(0.6f, 1.1f);
    a.duration = d;
    a.pose = [=](float t) {
      Pose p = stand;
      float u = std::clamp(t / d, 0.0f, 1.0f);
      float yaw = side_sign(first) * amount * std::sin(2.0f * kPi * u) * envelope(t, 0.0f, 0.3f, d, 0.3f);
      p.neck.y = 0.75f * yaw;
      p.spine.y = 0.35f * yaw;
      p.neck.x = -0.1f * std::sin(kPi * u);
      return p;
    };
    a.side = side_word(first);
    std::string other = side_word(1 - first);
    a.phrases = {"looks around", "looks to the " + a.side + " and then to the " + other,
                 "turns the head to look " + a.side + " and " + other, "glances around", "looks about, scanning the area"};
  } else if (name == "idle") {
    float d = rng.uniform(2.0f, 4.0f), sway = rng.uniform(0.01f, 0.025f), f = rng.uniform(0.2f, 0.4f);
    a.duration = d;
    a.pose = [=](float t) {
      Pose p = stand;
      p.pelvis.x = sway * std::sin(2.0f * kPi * f * t);
      p.spine.x = 0.02f * std::sin(2.0f * kPi * 0.25f * t);
      p.neck.y = 0.15f * std::sin(2.0f * kPi * 0.13f * t + 1.0f);
      return p;
    };
    a.phrases = {"stands still", "stands in place", "waits, standing", "stands idle", "stands and shifts weight",
                 "remains standing", "stays where they are"};
  } else {
    throw InvalidArgument("unknown action '" + name + "'");
  }
  return a;
}

// Actions that bend the legs with both feet planted or one foot moved: squat,
// sit, lie down, kneel, bow, pick up, kick, balance.
Action posture_action(const std::string& name, const Body& body, Rng& rng, const std::string& side) {
  const Pose stand = stand_pose(body);
  const int limb = parse_limb(side, rng);
  Action a;
  a.name = name;
  std::vector<Key> keys;
  auto squat_pose = [&](float depth) {
    Pose p = stand;
    p.pelvis.y = body.pelvis_height - depth * 0.55f * body.leg;
    p.pelvis.z = -0.18f * depth;
    p.pelvis_tilt.x = 0.5f * depth;
    p.spine.x = 0.25f * depth;
    p.neck.x = -0.4f * depth;
    for (int i = 0; i < 2; ++i) p.arm[i].wrist = arc_mix(p.arm[i].wrist, glm::vec3(0.0f, -0.05f, 0.9f * body.arm), depth);
    return p;
  };
  Pose sit = stand;
  sit.pelvis = {0.0f, 0.13f, -0.62f * body.leg};
  sit.pelvis_tilt.x = -0.25f;
  sit.spine.x = 0.3f;
  for (int i = 0; i < 2; ++i) {
    sit.arm[i].wrist = {0.02f, -0.38f, 0.3f};
    sit.leg[i].knee_out = 0.2f;
  }
  if (name == "squat") {
    int count = rng.integer(1, 3);
    float depth = rng.uniform(0.55f, 1.0f), period = rng.uniform(1.5f, 2.2f);
    float t = 0.0f;
    keys.push_back({t, stand});
    for (int k = 0; k < count; ++k) {
      keys.push_back({t + 0.5f * period, squat_pose(depth)});
      keys.push_back({t + 0.5f * period + 0.2f, squat_pose(depth)});
      t += period;
      keys.push_back({t, stand});
    }
    a.phrases = {count == 1 ? "squats down and stands back up" : "does " + std::to_string(count) + " squats",
                 depth > 0.8f ? "bends the knees into a deep squat" : "bends the knees and squats",
                 "squats", "lowers into a squat and rises again", "crouches down and stands back up", "does a squat"};
  } else if (name == "sit down" || name == "lie down") {
    float t = 0.0f;
    keys.push_back({t, stand});
    keys.push_back({t += 1.0f, squat_pose(0.8f)});
    keys.push_back({t += 0.9f, sit});
    if (name == "sit down") {
      keys.push_back({t += rng.uniform(1.0f, 3.0f), sit});
      keys.push_back({t += 0.9f, squat_pose(0.8f)});
      keys.push_back({t += 1.0f, stand});
      a.phrases = {"sits down on the ground and stands back up", "sits on the floor for a moment, then gets up",
                   "lowers to the ground, sits, and stands up again", "sits down and gets back up",
                   "takes a seat on the floor and stands up again", "has a seat on the ground, then rises",
                   "sits on the floor for a while and gets up", "settles onto the floor, then stands"};
    } else {
      Pose lie = stand;
      // Lying flat: the pelvis goes back far enough that the legs lie nearly
      // straight (knees about 165 degrees) from the hips to the planted heels.
      lie.pelvis_tilt.x = -1.45f;
      const glm::vec3 hip = euler_quat(lie.pelvis_tilt) * body.skeleton.offsets[kLeftHip];
      const float straight = 0.985f * (body.thigh + body.shin);
      const float rise = 0.11f + hip.y - stand.leg[kLeft].ankle.y;
      lie.pelvis = {0.0f, 0.11f, stand.leg[kLeft].ankle.z - hip.z - std::sqrt(std::max(0.0f, straight * straight - rise * rise))};
      lie.neck.x = 0.25f;
      for (int i = 0; i < 2; ++i) lie.arm[i].wrist = {0.1f, -0.93f * body.arm, 0.04f};
      keys.push_back({t += 1.2f, lie});
      keys.push_back({t += rng.uniform(1.0f, 2.5f), lie});
      a.phrases = {"lies down on the ground", "sits down and lies on the back", "lies down flat on the back",
                   "gets down and lies on the floor", "lays down flat on the floor", "lies on the ground, face up"};
    }
  } else if (name == "kneel") {
    // The kneeling leg steps back and its knee goes to the ground.
    Pose kneel = stand;
    kneel.pelvis = {0.0f, 0.06f + 0.98f * body.thigh + 0.08f, -0.3f};
    kneel.leg[limb].ankle = {side_sign(limb) * body.foot_half_width, 0.15f, -0.3f - 0.95f * body.shin};
    kneel.leg[limb].foot_pitch = 1.2f;
    kneel.spine.x = 0.1f;
    Pose step = blend(stand, kneel, 0.5f);
    step.leg[limb].ankle.y += 0.1f;
    step.leg[limb].planted = 0.0f;
    Pose kneel_down = kneel;
    float hold = rng.uniform(1.2f, 3.0f);
    float t = 0.0f;
    keys = {{t, stand}, {t += 0.6f, step}, {t += 0.7f, kneel_down}, {t += hold, kneel_down}, {t += 0.7f, step}, {t += 0.6f, stand}};
    // The knee is planted only while kneeling; the foot travels in between.
    for (size_t k = 1; k + 1 < keys.size(); ++k)
      if (k == 1 || k == 4) keys[k].pose.leg[limb].planted = 0.0f;
    a.side = side_word(limb);
    a.phrases = {"kneels down on the " + a.side + " knee", "goes down on one knee, the " + a.side + ", and gets back up",
                 "kneels on the " + a.side + " knee for a moment", "drops to the " + a.side + " knee and stands up",
                 "takes a knee, the " + a.side + " one", "gets down on the " + a.side + " knee"};
  } else if (name == "bow") {
    return make_bow(body, rng, rng.uniform(2.0f, 3.0f), rng.uniform(0.45f, 1.0f));
  } else if (name == "pick up") {
    Pose down = squat_pose(0.55f);
    down.spine.x = 0.7f;
    down.pelvis_tilt.x = 0.5f;
    down.arm[limb].reach = {side_sign(limb) * 0.16f, 0.05f, 0.38f};
    down.arm[limb].reach_weight = 1.0f;
    Pose hold = stand;
    hold.arm[limb].wrist = {-0.08f, -0.28f, 0.3f};
    float t = 0.0f;
    keys = {{t, stand}, {t += 1.0f, down}, {t += 0.4f, down}, {t += 1.0f, hold}, {t += rng.uniform(0.5f, 1.2f), hold}};
    a.side = side_word(limb);
    a.phrases = {"picks something up from the ground with the " + a.side + " hand", "bends down and picks up an object",
                 "reaches down to the floor and picks something up with the " + a.side + " hand",
                 "bends over to pick something up with the " + a.side + " hand",
                 "grabs something off the floor with the " + a.side + " hand"};
  } else if (name == "kick") {
    Pose guard = guard_pose(body);
    guard.pelvis.x = -side_sign(limb) * 0.5f * body.foot_half_width;
    Pose chamber = guard, extend = guard;
    float height = rng.uniform(0.45f, 0.75f) * body.pelvis_height;
    chamber.leg[limb].ankle = {side_sign(limb) * body.foot_half_width, 0.6f * height, 0.25f};
    chamber.leg[limb].planted = 0.0f;
    // The extended kick straightens the leg: the ankle goes nearly a full leg
    // length from the hip (whose height follows the guard stance and the lean
    // back), so the knee opens to about 165 degrees at the top of the kick.
    extend.pelvis_tilt.x = -0.2f;
    const glm::vec3 hip = glm::vec3(extend.pelvis.x, extend.pelvis.y, extend.pelvis.z) +
                          euler_quat(extend.pelvis_tilt) * body.skeleton.offsets[limb == kLeft ? kLeftHip : kRightHip];
    const float straight = 0.99f * (body.thigh + body.shin), rise = std::max(0.0f, hip.y - height);
    const float ahead = std::sqrt(std::max(0.04f, straight * straight - rise * rise));
    extend.leg[limb].ankle = {side_sign(limb) * body.foot_half_width, height, hip.z + ahead};
    extend.leg[limb].planted = 0.0f;
    extend.leg[limb].foot_pitch = 0.5f;
    Pose back = chamber;
    float t = 0.0f;
    keys = {{t, stand}, {t += 0.5f, guard}, {t += 0.3f, chamber}, {t += 0.18f, extend}, {t += 0.12f, extend},
            {t += 0.25f, back}, {t += 0.3f, guard}, {t += 0.6f, stand}};
    keys[6].pose.leg[limb].planted = 0.0f;  // the foot is still landing
    a.side = side_word(limb);
    a.phrases = {"kicks with the " + a.side + " leg", "kicks forward with the " + a.side + " foot",
                 "does a front kick with the " + a.side + " leg", "raises the " + a.side + " knee and kicks",
                 "kicks out with the " + a.side + " leg", "kicks a ball with the " + a.side + " foot",
                 "swings the " + a.side + " leg in a kick"};
  } else if (name == "balance on one leg") {
    // limb is the standing leg; the other foot is lifted.
    const int lift = 1 - limb;
    Pose bal = stand;
    bal.pelvis.x = side_sign(limb) * 0.8f * body.foot_half_width;
    bool knee_up = rng.chance(0.5f);
    bal.leg[lift].ankle = knee_up ? glm::vec3(side_sign(lift) * body.foot_half_width, 0.42f, 0.12f)
                                  : glm::vec3(side_sign(lift) * body.foot_half_width, 0.36f, -0.25f);
    bal.leg[lift].planted = 0.0f;
    bal.leg[lift].foot_pitch = 0.4f;
    for (int i = 0; i < 2; ++i) bal.arm[i].wrist = {0.9f * body.arm, 0.0f, 0.05f};
    float hold = rng.uniform(1.5f, 3.5f);
    Pose wobble = bal;
    wobble.pelvis_tilt.z = 0.04f;
    wobble.spine.z = -0.06f;
    float t = 0.0f;
    keys = {{t, stand}, {t += 0.8f, bal}, {t += 0.5f * hold, wobble}, {t += 0.5f * hold, bal}, {t += 0.8f, stand}};
    keys[1].pose.leg[lift].planted = 0.0f;
    a.side = side_word(limb);
    a.phrases = {"balances on the " + a.side + " leg", "stands on the " + a.side + " foot with the arms out",
                 "lifts the " + side_word(lift) + " foot and balances on the " + a.side + " leg",
                 "holds a one-legged stance on the " + a.side + " leg", "stands on one leg, the " + a.side};
  } else {
    throw InvalidArgument("unknown action '" + name + "'");
  }
  a.duration = keys.back().time;
  a.pose = [keys](float t) { return keyed(keys, t); };
  return a;
}

}  // namespace

Action make_idle(const Body& body, Rng& rng, float duration) {
  Action a = upper_body_action("idle", body, rng, "");
  a.duration = duration;
  return a;
}

Action make_walk(const Body& body, Rng& rng, float speed, float duration, float yaw_rate, float direction,
                 const std::string& name) {
  GaitParams g;
  if (speed > 2.6f) {
    g.period = 0.66f, g.stance = 0.36f, g.step_height = 0.14f, g.bob = 0.035f, g.crouch = 0.06f, g.lean = 0.2f,
    g.elbow_bend = 0.95f, g.arm_swing = 0.2f;
  } else if (speed > 1.7f) {
    g.period = 0.75f, g.stance = 0.44f, g.step_height = 0.11f, g.bob = 0.025f, g.crouch = 0.04f, g.lean = 0.12f,
    g.elbow_bend = 0.85f, g.arm_swing = 0.16f;
  } else {
    g.period = std::clamp(1.25f - 0.3f * (speed - 1.0f), 0.9f, 1.35f);
    g.arm_swing = 0.12f + 0.1f * speed;
  }
  g.phase_offset = rng.uniform(0.0f, 1.0f);
  glm::vec3 v = speed * glm::vec3(std::sin(direction), 0.0f, std::cos(direction));
  Action a = gait_action(body, g, [v](float) { return v; }, [yaw_rate](float) { return yaw_rate; }, duration,
                         speed > 1.7f ? 0.9f : 0.7f, true);
  a.name = name;
  return a;
}

Action make_wave(const Body& body, Rng& rng, int mask, float duration) {
  Pose stand = stand_pose(body);
  float f = rng.uniform(1.5f, 2.5f), amp = rng.uniform(0.08f, 0.16f), height = rng.uniform(0.25f, 0.4f);
  Action a;
  a.name = "wave";
  a.duration = duration;
  a.pose = [=](float t) {
    Pose p = stand;
    float w = envelope(t, 0.0f, 0.5f, duration, 0.5f);
    for (int i = 0; i < 2; ++i) {
      if (!(mask & (1 << i))) continue;
      float osc = amp * std::sin(2.0f * kPi * f * t + (i == kRight ? kPi : 0.0f));
      glm::vec3 raised(0.22f + osc, height * body.arm + 0.08f, 0.12f);
      p.arm[i].wrist = arc_mix(p.arm[i].wrist, raised, w);
      p.arm[i].pole = glm::mix(p.arm[i].pole, glm::vec3(0.5f, -0.4f, -1.0f), w);
    }
    return p;
  };
  if (mask == 3) {
    a.side = "both";
    a.phrases = {"waves with both hands", "waves both arms above the head", "raises both hands and waves",
                 "waves enthusiastically with both arms", "waves both hands in the air"};
  } else {
    a.side = mask == 1 ? "left" : "right";
    a.phrases = {"waves with the " + a.side + " hand", "raises the " + a.side + " hand and waves",
                 "waves the " + a.side + " arm in greeting", "waves hello with the " + a.side + " hand",
                 "gives a wave with the " + a.side + " hand", "lifts the " + a.side + " hand and waves",
                 "waves goodbye with the " + a.side + " hand", "says hi, waving the " + a.side + " hand"};
  }
  return a;
}

Action make_bow(const Body& body, Rng& rng, float duration, float depth) {
  Pose stand = stand_pose(body);
  Pose bow = stand;
  bow.spine.x = 0.75f * depth;
  bow.pelvis_tilt.x = 0.35f * depth;
  bow.pelvis.z = -0.06f * depth;
  bow.neck.x = 0.15f;
  // The arms hang down with gravity instead of turning with the chest.
  for (int i = 0; i < 2; ++i) bow.arm[i].wrist = hanging_wrist(body, bow.pelvis_tilt.x + bow.spine.x);
  bool hand_on_chest = rng.chance(0.25f);
  if (hand_on_chest) bow.arm[kRight].wrist = {-0.12f, -0.3f, 0.22f};
  float down = 0.25f * duration, hold = 0.25f * duration;
  std::vector<Key> keys = {{0.0f, stand}, {down + 0.1f, bow}, {down + hold + 0.1f, bow}, {duration, stand}};
  Action a;
  a.name = "bow";
  a.duration = duration;
  a.pose = [keys](float t) { return keyed(keys, t); };
  a.phrases = {depth > 0.8f ? "bows deeply" : "bows", "takes a bow", "bends forward in a bow",
               hand_on_chest ? "bows with the right hand on the chest" : "bows politely", "bows to an audience"};
  if (hand_on_chest) a.side = "right";
  return a;
}

Action make_dance(const Body& body, Rng& rng, float duration) {
  GaitParams g;
  g.period = rng.uniform(0.8f, 1.1f), g.stance = 0.62f, g.step_height = 0.06f, g.stance_width = 0.04f, g.arm_swing = 0.0f;
  const float sway = rng.uniform(0.3f, 0.5f), period = g.period;
  const int style = rng.integer(0, 2);
  Action base = gait_action(body, g, [sway, period](float t) { return glm::vec3(sway * std::cos(2.0f * kPi * t / period), 0, 0); },
                            [](float) { return 0.0f; }, duration, 0.6f);
  auto gait = base.pose;
  Action a;
  a.name = "dance";
  a.duration = duration;
  a.pose = [=](float t) {
    Pose p = gait(t);
    float w = envelope(t, 0.0f, 0.6f, duration, 0.6f);
    float beat = std::sin(2.0f * kPi * t / period);
    p.pelvis.y -= w * 0.03f * (0.5f + 0.5f * std::cos(4.0f * kPi * t / period));
    p.spine.z = w * 0.12f * beat;
    for (int i = 0; i < 2; ++i) {
      float s = i == kLeft ? beat : -beat;
      glm::vec3 target = style == 0 ? glm::vec3(0.25f, 0.35f + 0.15f * s, 0.15f)          // arms up, alternating
                         : style == 1 ? glm::vec3(0.05f, -0.3f, 0.3f + 0.12f * s)          // arms pumping at the chest
                                      : glm::vec3(0.45f + 0.1f * s, 0.1f * s, 0.1f);       // arms out, waving
      p.arm[i].wrist = arc_mix(p.arm[i].wrist, target, w);
      p.arm[i].pole = glm::mix(p.arm[i].pole, glm::vec3(0.5f, -0.4f, -1.0f), w);
    }
    return p;
  };
  a.phrases = style == 0 ? std::vector<std::string>{"dances with the arms up", "dances, swaying from side to side", "does some dance steps, raising the arms"}
              : style == 1 ? std::vector<std::string>{"dances in place", "does some dance steps", "dances, pumping the arms"}
                           : std::vector<std::string>{"dances with the arms out", "does a little dance", "dances, stepping side to side"};
  return a;
}

Action make_single_action(const std::string& name, const Body& body, Rng& rng, const std::string& side) {
  static const std::vector<std::string> gaits = {"walk", "jog", "run", "walk backwards", "sidestep", "turn", "spin", "crawl", "stumble"};
  static const std::vector<std::string> jumps = {"jump in place", "jump forward", "hop on one leg"};
  static const std::vector<std::string> postures = {"squat", "sit down", "lie down", "kneel", "bow", "pick up", "kick", "balance on one leg"};
  if (std::find(gaits.begin(), gaits.end(), name) != gaits.end()) return walk_like(name, body, rng, side);
  if (std::find(jumps.begin(), jumps.end(), name) != jumps.end()) return jump_like(name, body, rng, side);
  if (std::find(postures.begin(), postures.end(), name) != postures.end()) return posture_action(name, body, rng, side);
  if (name == "wave") {
    int mask = side == "left" ? 1 : side == "right" ? 2 : side == "both" ? 3 : rng.pick(std::vector<int>{1, 2, 2, 3});
    return make_wave(body, rng, mask, rng.uniform(2.0f, 3.5f));
  }
  if (name == "dance") return make_dance(body, rng, rng.uniform(3.0f, 6.0f));
  return upper_body_action(name, body, rng, side);
}

}  // namespace umf::choreo
