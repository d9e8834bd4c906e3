// Two-person scenes: each interaction places the two bodies relative to each
// other (face-to-face distance from arm lengths, side by side, following,
// circling) and gives each a timeline whose reaches target the partner.
#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "choreography_detail.h"
#include "umf/core/error.h"

namespace umf {

const std::vector<std::string>& pair_interaction_names() {
  static const std::vector<std::string> names = {
      "shake hands", "hug", "high five", "wave at each other", "bow to each other", "push", "pull",
      "punch and dodge", "kick and block", "fight", "dance together", "walk side by side", "follow", "chase",
      "pass an object", "approach and greet", "argue", "help up", "circle around each other"};
  return names;
}

namespace choreo {
namespace {

struct Person {
  Body body;
  Timeline timeline;
  glm::vec3 origin{0.0f};
  float heading = 0.0f;
};

Action custom(const std::string& name, float duration, std::function<Pose(float)> pose) {
  Action a;
  a.name = name;
  a.duration = duration;
  a.pose = std::move(pose);
  return a;
}

// Forward distance from the body at which the wrist can reach a point `drop`
// below the shoulder on the body's midline, with a forward lean.
float reach_forward(const Body& b, float drop, float extension = 0.93f) {
  float r = extension * b.arm;
  float lateral = b.shoulder_half_width;
  return std::sqrt(std::max(0.01f, r * r - lateral * lateral - drop * drop)) + 0.06f;
}

// Distance a walk of that speed and duration covers (its ramps halve speed
// over `ramp` seconds at each end).
float walk_distance(float speed, float duration, float ramp) { return speed * (duration - ramp); }

// A reach of one arm to a fixed point of the heading frame over [t0, t1].
Action reach_action(const std::string& name, const Body& body, int limb, float duration, float t0, float t1,
                    std::function<glm::vec3(float)> target, float lean) {
  Pose stand = stand_pose(body);
  return custom(name, duration, [=](float t) {
    Pose p = stand;
    float w = envelope(t, t0, 0.5f, t1, 0.5f);
    p.arm[limb].reach = target(t);
    p.arm[limb].reach_weight = w;
    p.arm[limb].pole = {0.5f, -1.0f, -0.3f};
    p.spine.x = lean * w;
    return p;
  });
}

void pad_to(Person& p, float duration, Rng& rng) {
  float rest = duration - p.timeline.duration();
  if (rest > 0.05f) {
    Action idle = make_idle(p.body, rng, rest);
    p.timeline.actions.push_back(idle);
  }
}

}  // namespace
}  // namespace choreo

PairScene generate_pair_scene(uint64_t seed, float fps, const std::string& interaction) {
  using namespace choreo;
  const auto& names = pair_interaction_names();
  if (!interaction.empty() && std::find(names.begin(), names.end(), interaction) == names.end())
    throw InvalidArgument("unknown interaction '" + interaction + "'");
  if (!(fps > 0.0f)) throw InvalidArgument("fps must be positive");
  Rng rng(seed);
  const std::string kind = interaction.empty() ? rng.pick(names) : interaction;
  Person a, b;
  a.body = make_body(make_skeleton(random_proportions(rng)));
  b.body = make_body(make_skeleton(random_proportions(rng)));
  const Body& A = a.body;
  const Body& B = b.body;
  // Face to face by default: a at the origin facing +Z, b at distance D facing -Z.
  b.heading = kPi;
  auto face_to_face = [&](float distance) { b.origin = {0.0f, 0.0f, distance}; };
  const float lead = rng.uniform(0.3f, 0.7f);
  a.timeline.actions.push_back(make_idle(A, rng, lead));
  // Formations start together; face-to-face interactions may start a little apart in time.
  static const std::vector<std::string> in_step = {"walk side by side", "follow", "chase", "circle around each other",
                                                   "dance together", "pull", "approach and greet", "hug"};
  const bool together = std::find(in_step.begin(), in_step.end(), kind) != in_step.end();
  b.timeline.actions.push_back(make_idle(B, rng, lead + (together ? 0.0f : rng.uniform(0.0f, 0.3f))));
  for (Person* p : {&a, &b}) p->timeline.actions.back().phrases.clear();
  std::vector<std::string> captions;

  if (kind == "shake hands" || kind == "pass an object" || kind == "pull") {
    const bool pass = kind == "pass an object";
    float drop = pass ? 0.42f : 0.3f;
    float da = reach_forward(A, drop), db = reach_forward(B, drop);
    float gap = pass ? 0.02f : 0.04f;
    face_to_face(da + db);
    float h = 0.5f * (A.shoulder_height + B.shoulder_height) - drop;
    float d = pass ? 3.0f : rng.uniform(2.2f, 3.2f);
    float shake = rng.uniform(1.8f, 2.6f);
    float give = pass ? 0.3f : 0.0f;
    int limb = kRight;
    auto target_a = [=](float t) { return glm::vec3(0.0f, h + (pass ? 0.0f : 0.035f * std::sin(2 * kPi * shake * t)), da - gap); };
    auto target_b = [=](float t) { return glm::vec3(0.0f, h + (pass ? 0.0f : 0.035f * std::sin(2 * kPi * shake * t)), db - gap); };
    a.timeline.actions.push_back(reach_action(kind, A, limb, d, 0.0f, d - (pass ? 0.6f : 0.0f), target_a, 0.15f));
    b.timeline.actions.push_back(reach_action(kind, B, limb, d, give, d, target_b, 0.15f));
    if (kind == "pull") {
      // b is pulled towards a, who steps back: both move the same way so the hands stay joined.
      float s = rng.uniform(0.4f, 0.7f), dw = rng.uniform(2.0f, 3.0f);
      Action back = make_walk(A, rng, s, dw, 0.0f, kPi, "pull");
      Action fwd = make_walk(B, rng, s, dw, 0.0f, 0.0f, "pull");
      // While walking the joined hands keep their place in each walker's frame.
      auto hold = [](Action walk, std::function<glm::vec3(float)> target, float lean) {
        auto base = walk.pose;
        walk.pose = [base, target, lean](float t) {
          Pose p = base(t);
          p.arm[kRight].reach = target(0.0f);
          p.arm[kRight].reach_weight = 1.0f;
          p.arm[kRight].pole = {0.5f, -1.0f, -0.3f};
          p.spine.x += lean;
          return p;
        };
        return walk;
      };
      a.timeline.actions.back().duration = 1.6f;
      b.timeline.actions.back().duration = 1.6f;
      Action pa = hold(back, target_a, -0.1f), pb = hold(fwd, target_b, 0.25f);
      a.timeline.actions.push_back(pa);
      b.timeline.actions.push_back(pb);
      captions = {"one person grabs the other's hand and pulls them forward.",
                  "a person pulls another person by the hand while walking backwards.",
                  "two people hold hands and one pulls the other along.",
                  "someone takes the other person's right hand and drags them forward."};
    } else if (pass) {
      captions = {"one person hands an object to the other with the right hand.",
                  "a person passes something to another person, who takes it with the right hand.",
                  "two people face each other and one gives the other an object.",
                  "someone holds out an object and the other person takes it."};
    } else {
      captions = {"two people shake hands with their right hands.", "two people face each other and shake hands.",
                  "a person shakes the right hand of another person.", "two people greet each other with a handshake.",
                  "two people meet and shake hands.", "two colleagues shake right hands in greeting.",
                  "a pair of people shake hands."};
    }
  } else if (kind == "hug" || kind == "approach and greet") {
    const bool hug = kind == "hug";
    float s = rng.uniform(0.8f, 1.2f), dw = rng.uniform(2.0f, 3.5f), ramp = 0.7f;
    float travel = walk_distance(s, dw, ramp);
    float final_gap = hug ? rng.uniform(0.34f, 0.4f) : rng.uniform(1.3f, 1.8f);
    face_to_face(final_gap + 2.0f * travel);
    a.timeline.actions.push_back(make_walk(A, rng, s, dw));
    b.timeline.actions.push_back(make_walk(B, rng, s, dw));
    if (hug) {
      float d = rng.uniform(2.0f, 3.5f);
      for (Person* p : {&a, &b}) {
        const Body& body = p->body;
        float partner = final_gap;
        Pose stand = stand_pose(body);
        p->timeline.actions.push_back(custom("hug", d, [=](float t) {
          Pose q = stand;
          float w = envelope(t, 0.0f, 0.6f, d, 0.6f);
          q.arm[kLeft].reach = {0.16f, body.shoulder_height - 0.12f, partner + 0.08f};
          q.arm[kRight].reach = {-0.16f, body.shoulder_height - 0.3f, partner + 0.06f};
          for (int i = 0; i < 2; ++i) {
            q.arm[i].reach_weight = w;
            q.arm[i].pole = {1.0f, 0.0f, -0.2f};
          }
          q.neck.y = 0.5f * w;
          return q;
        }));
      }
      captions = {"two people walk towards each other and hug.", "two people embrace each other.",
                  "two people approach and give each other a hug.", "a person hugs another person tightly.",
                  "two friends walk up to each other and embrace.", "two people hug each other warmly."};
    } else {
      bool wave = rng.chance(0.5f);
      if (wave) {
        int mask = rng.chance(0.7f) ? 2 : 1;
        a.timeline.actions.push_back(make_wave(A, rng, mask, rng.uniform(2.0f, 3.0f)));
        b.timeline.actions.push_back(make_wave(B, rng, mask, rng.uniform(2.0f, 3.0f)));
        std::string hand = mask == 2 ? "right" : "left";
        captions = {"two people walk towards each other and wave with their " + hand + " hands.",
                    "two people approach each other and greet with a wave.",
                    "two people meet and wave hello to each other.", "two people walk up to each other and wave."};
      } else {
        a.timeline.actions.push_back(make_bow(A, rng, 2.2f, rng.uniform(0.4f, 0.8f)));
        b.timeline.actions.push_back(make_bow(B, rng, 2.2f, rng.uniform(0.4f, 0.8f)));
        captions = {"two people walk towards each other and bow.", "two people approach each other and greet with a bow.",
                    "two people meet and bow to each other.", "two people walk up to each other and bow in greeting."};
      }
    }
  } else if (kind == "high five") {
    float rise = 0.3f;
    float da = reach_forward(A, -rise, 0.95f) - 0.04f, db = reach_forward(B, -rise, 0.95f) - 0.04f;
    face_to_face(da + db);
    float h = 0.5f * (A.shoulder_height + B.shoulder_height) + rise;
    float d = rng.uniform(1.6f, 2.2f);
    // a's right hand meets b's left hand: both on the world -X side.
    a.timeline.actions.push_back(reach_action(kind, A, kRight, d, 0.0f, d, [=](float) { return glm::vec3(-0.12f, h, da - 0.02f); }, 0.1f));
    b.timeline.actions.push_back(reach_action(kind, B, kLeft, d, 0.0f, d, [=](float) { return glm::vec3(0.12f, h, db - 0.02f); }, 0.1f));
    captions = {"two people give each other a high five.", "two people slap hands above their heads in a high five.",
                "a person gives a high five to another person.", "two people raise their hands and high five.",
                "two friends high five each other."};
  } else if (kind == "wave at each other" || kind == "bow to each other") {
    face_to_face(kind == "bow to each other" ? rng.uniform(1.4f, 2.0f) : rng.uniform(2.5f, 4.0f));
    if (kind == "wave at each other") {
      int ma = rng.chance(0.7f) ? 2 : rng.chance(0.5f) ? 1 : 3, mb = rng.chance(0.7f) ? 2 : rng.chance(0.5f) ? 1 : 3;
      a.timeline.actions.push_back(make_wave(A, rng, ma, rng.uniform(2.0f, 3.5f)));
      b.timeline.actions.push_back(make_wave(B, rng, mb, rng.uniform(2.0f, 3.5f)));
      captions = {"two people wave at each other.", "two people standing apart wave to each other.",
                  "two people greet each other from a distance by waving.", "a person waves at another person who waves back."};
      if (ma == mb && ma != 3)
        captions.push_back(std::string("two people wave at each other with their ") + (ma == 2 ? "right" : "left") + " hands.");
    } else {
      float depth = rng.uniform(0.5f, 1.0f);
      a.timeline.actions.push_back(make_bow(A, rng, 2.4f, depth));
      b.timeline.actions.push_back(make_bow(B, rng, 2.4f, depth * rng.uniform(0.8f, 1.1f)));
      captions = {"two people bow to each other.", "two people face each other and bow.", "two people exchange bows.",
                  "a person bows to another person, who bows back."};
    }
  } else if (kind == "push") {
    float dist = 0.62f + 0.5f * (A.arm - 0.53f);
    face_to_face(dist);
    float d = 1.4f;
    Pose sa = stand_pose(A);
    float chest = B.shoulder_height - 0.18f;
    a.timeline.actions.push_back(custom("push", d + 2.5f, [=](float t) {
      Pose p = sa;
      float w = envelope(t, 0.1f, 0.5f, d, 0.3f);
      for (int i = 0; i < 2; ++i) {
        p.arm[i].reach = {side_sign(i) * 0.14f, chest, dist - 0.12f};
        p.arm[i].reach_weight = w;
        p.arm[i].pole = {0.5f, -1.0f, -0.3f};
      }
      p.spine.x = 0.2f * w;
      return p;
    }));
    b.timeline.actions.back().duration = lead + d - 0.2f;
    float s = rng.uniform(0.6f, 0.9f);
    Action back = make_walk(B, rng, s, 2.2f, 0.0f, kPi, "push");
    auto base = back.pose;
    back.pose = [base](float t) { Pose p = base(t); p.spine.x -= 0.2f * envelope(t, 0.0f, 0.2f, 2.2f, 0.8f); return p; };
    b.timeline.actions.push_back(back);
    captions = {"one person pushes the other, who stumbles backwards.", "a person shoves another person with both hands.",
                "someone pushes the person in front of them away.", "a person pushes another person in the chest."};
  } else if (kind == "punch and dodge" || kind == "kick and block" || kind == "fight") {
    float dist = kind == "kick and block" ? rng.uniform(1.05f, 1.2f) : rng.uniform(0.95f, 1.1f);
    face_to_face(dist);
    int exchanges = kind == "fight" ? rng.integer(3, 5) : 1;
    float period = rng.uniform(0.9f, 1.2f);
    float d = 0.6f + exchanges * period + 0.6f;
    const bool kick = kind == "kick and block";
    int limb = rng.chance(0.6f) ? kRight : kLeft;
    if (kick) {
      a.timeline.actions.push_back(make_single_action("kick", A, rng, limb == kRight ? "right" : "left"));
      float hit = 0.98f, dk = a.timeline.actions.back().duration;
      Pose g = guard_pose(B);
      b.timeline.actions.push_back(custom("block", dk, [=](float t) {
        Pose p = blend(stand_pose(B), g, envelope(t, 0.0f, 0.4f, dk, 0.4f));
        float w = envelope(t, hit - 0.35f, 0.25f, hit + 0.35f, 0.3f);
        for (int i = 0; i < 2; ++i) p.arm[i].wrist = arc_mix(p.arm[i].wrist, glm::vec3(-0.12f, -0.3f, 0.3f), w);
        p.spine.x += 0.2f * w;
        return p;
      }));
      std::string leg = limb == kRight ? "right" : "left";
      captions = {"one person kicks with the " + leg + " leg and the other blocks the kick.",
                  "a person kicks at another person, who blocks with both arms.",
                  "someone throws a " + leg + " kick and the other person defends.",
                  "two people spar, one kicking and the other blocking."};
    } else {
      Pose ga = guard_pose(A), gb = guard_pose(B);
      auto fighter = [=](const Body& body, const Pose& g, bool attacks_first, uint64_t style) {
        return custom(kind, d, [=](float t) {
          Pose p = blend(stand_pose(body), g, envelope(t, 0.0f, 0.5f, d, 0.5f));
          float tc = t - 0.6f;
          int k = static_cast<int>(std::floor(tc / period));
          if (tc < 0 || k >= exchanges) return p;
          float u = (tc - k * period) / period;
          bool attacking = (k % 2 == 0) == attacks_first;
          int arm = ((k / 2) % 2 == 0) ? limb : 1 - limb;
          if (attacking) {
            float ext = u < 0.25f ? ease_in_out(u / 0.25f) : 1.0f - ease_in_out((u - 0.25f) / 0.5f);
            p.arm[arm].wrist = arc_mix(p.arm[arm].wrist, glm::vec3(-0.12f, 0.04f, 0.95f * body.arm), ext);
            p.spine.y += -side_sign(arm) * 0.25f * ext;
          } else {
            float dodge = u < 0.2f ? ease_in_out(u / 0.2f) : 1.0f - ease_in_out((u - 0.2f) / 0.6f);
            // Lean away from the incoming fist (the attacker's right is our left).
            float dir = (style % 2 == 0) ? 1.0f : -1.0f;
            p.spine.z += dir * 0.35f * dodge;
            p.spine.x -= 0.15f * dodge;
            p.pelvis.x += -dir * 0.06f * dodge;
            p.neck.z += dir * 0.2f * dodge;
          }
          return p;
        });
      };
      if (kind == "punch and dodge") {
        a.timeline.actions.push_back(fighter(A, ga, true, rng.next()));
        b.timeline.actions.push_back(fighter(B, gb, false, rng.next()));
        std::string hand = limb == kRight ? "right" : "left";
        captions = {"one person throws a " + hand + " punch and the other dodges it.",
                    "a person punches at another person, who leans away to dodge.",
                    "someone swings a punch with the " + hand + " fist and the other person evades it.",
                    "two people spar: one punches, the other ducks out of the way."};
      } else {
        a.timeline.actions.push_back(fighter(A, ga, true, rng.next()));
        b.timeline.actions.push_back(fighter(B, gb, false, rng.next()));
        captions = {"two people fight, trading punches and dodging.", "two people box with each other.",
                    "two people spar, taking turns to punch and evade.", "two fighters exchange punches."};
      }
    }
  } else if (kind == "dance together") {
    face_to_face(rng.uniform(1.0f, 1.4f));
    float d = rng.uniform(3.5f, 6.0f);
    Rng shared(rng.next());
    Rng copy = shared;
    a.timeline.actions.push_back(make_dance(A, shared, d));
    b.timeline.actions.push_back(make_dance(B, copy, d));
    captions = {"two people dance together facing each other.", "two people dance face to face.",
                "a couple dances together.", "two people do the same dance steps facing each other."};
  } else if (kind == "walk side by side" || kind == "follow" || kind == "chase") {
    b.heading = 0.0f;
    float dw = rng.uniform(3.0f, 6.0f);
    if (kind == "walk side by side") {
      float offset = rng.uniform(0.6f, 0.9f);
      float s = rng.uniform(0.9f, 1.4f);
      float curve = rng.chance(0.3f) ? (rng.chance(0.5f) ? 1.0f : -1.0f) * rng.uniform(0.2f, 0.35f) : 0.0f;
      b.origin = {-offset, 0.0f, 0.0f};  // b walks on a's right
      // On a curve the outer walker goes faster: speed = yaw rate x radius.
      // Both circle one centre: b, offset to the right, needs speed + yaw rate x offset.
      float sa = s, sb = s + curve * offset;
      a.timeline.actions.push_back(make_walk(A, rng, sa, dw, curve));
      b.timeline.actions.push_back(make_walk(B, rng, sb, dw, curve));
      captions = {"two people walk side by side.", "two people walk forward next to each other.",
                  "two people stroll together side by side.", "a person walks beside another person.",
                  "two people walk alongside each other.", "a pair walks forward together, side by side."};
      if (curve != 0.0f) captions.push_back(std::string("two people walk side by side, turning to the ") + (curve > 0 ? "left." : "right."));
    } else if (kind == "follow") {
      float s = rng.uniform(0.9f, 1.3f), gap = rng.uniform(1.3f, 2.0f);
      float curve = rng.chance(0.3f) ? (rng.chance(0.5f) ? 1.0f : -1.0f) * rng.uniform(0.2f, 0.35f) : 0.0f;
      // b starts behind a on a's own path (a circle when curving).
      if (curve == 0.0f) {
        b.origin = {0.0f, 0.0f, -gap};
      } else {
        float R = s / curve, theta = -gap / R;
        b.origin = {R * (1.0f - std::cos(theta)), 0.0f, R * std::sin(theta)};
        b.heading = theta;
      }
      a.timeline.actions.push_back(make_walk(A, rng, s, dw, curve));
      b.timeline.actions.push_back(make_walk(B, rng, s, dw, curve));
      captions = {"one person follows another person.", "a person walks behind another person, following them.",
                  "two people walk in single file.", "someone follows the person walking in front of them."};
    } else {
      float s1 = rng.uniform(2.4f, 3.0f), gap = rng.uniform(3.0f, 4.0f), ramp = 0.9f;
      float ds = std::min(rng.uniform(0.3f, 0.8f), (gap - 1.2f) / (dw - ramp));
      b.origin = {0.0f, 0.0f, -gap};
      a.timeline.actions.push_back(make_walk(A, rng, s1, dw, 0.0f, 0.0f, "chase"));
      b.timeline.actions.push_back(make_walk(B, rng, s1 + ds, dw, 0.0f, 0.0f, "chase"));
      captions = {"one person chases another person.", "a person runs after another person who is running away.",
                  "two people run, one chasing the other.", "someone runs to catch up with the person in front."};
    }
  } else if (kind == "argue") {
    face_to_face(rng.uniform(1.2f, 1.6f));
    float d = rng.uniform(3.5f, 6.0f), turn = rng.uniform(0.9f, 1.4f);
    for (int who = 0; who < 2; ++who) {
      Person& p = who == 0 ? a : b;
      const Body body = p.body;
      float f = rng.uniform(1.5f, 2.5f);
      Pose stand = stand_pose(body);
      p.timeline.actions.push_back(custom("argue", d, [=](float t) {
        Pose q = stand;
        float w = envelope(t, 0.0f, 0.5f, d, 0.5f);
        bool speaking = (static_cast<int>(std::floor(t / turn)) % 2) == who;
        float talk = speaking ? 1.0f : 0.3f;
        for (int i = 0; i < 2; ++i) {
          float osc = std::sin(2.0f * kPi * f * t + i * 1.7f);
          glm::vec3 g(0.12f + 0.08f * osc * talk, -0.32f + 0.1f * talk + 0.06f * osc * talk, 0.3f);
          q.arm[i].wrist = arc_mix(q.arm[i].wrist, g, w * (i == kRight ? 1.0f : 0.7f + 0.3f * talk));
          q.arm[i].pole = {0.7f, -1.0f, -0.3f};
        }
        q.neck.x = w * 0.08f * std::sin(2.0f * kPi * 1.3f * t) * talk;
        q.spine.x = w * 0.08f * talk;
        return q;
      }));
    }
    captions = {"two people argue, gesturing with their hands.", "two people have a heated discussion with lots of gestures.",
                "two people face each other and argue, waving their arms.", "a person argues with another person."};
  } else if (kind == "help up") {
    // b sits on the ground with its feet toward a; a reaches down and pulls b up.
    float feet_gap = 0.5f;
    face_to_face(feet_gap);
    Pose sit = stand_pose(B);
    sit.pelvis = {0.0f, 0.13f, -0.62f * B.leg};
    sit.pelvis_tilt.x = -0.25f;
    sit.spine.x = 0.3f;
    for (int i = 0; i < 2; ++i) sit.arm[i].wrist = {0.02f, -0.38f, 0.3f};
    Pose squat = stand_pose(B);
    squat.pelvis = {0.0f, B.pelvis_height - 0.45f * B.leg, -0.15f};
    squat.pelvis_tilt.x = 0.45f;
    squat.spine.x = 0.2f;
    Pose up = stand_pose(B);
    // The hands meet where both can reach: above the seated person's
    // shoulder line and within the helper's arm when bent over it.
    float low = 0.85f, high = 0.5f * (A.shoulder_height + B.shoulder_height) - 0.45f;
    float meet = 0.5f * feet_gap + 0.2f;
    auto hand = [=](float t, float t_up, float t_done) {
      float u = std::clamp((t - t_up) / (t_done - t_up), 0.0f, 1.0f);
      return low + (high - low) * ease_in_out(u);
    };
    float hold = rng.uniform(0.8f, 1.4f), t_reach = 1.0f, t_up = t_reach + hold, t_done = t_up + 1.6f, d = t_done + 1.2f;
    a.timeline.actions.clear();
    b.timeline.actions.clear();
    Pose sa = stand_pose(A);
    a.timeline.actions.push_back(custom("help up", d, [=](float t) {
      Pose p = sa;
      float w = envelope(t, 0.2f, t_reach - 0.2f, d, 0.8f);
      float bend = 1.0f - std::clamp((t - t_up) / (t_done - t_up), 0.0f, 1.0f);
      p.arm[kRight].reach = {0.0f, hand(t, t_up, t_done), meet - 0.02f};
      p.arm[kRight].reach_weight = w;
      p.arm[kRight].pole = {0.5f, -1.0f, -0.3f};
      p.spine.x = w * (0.25f + 0.55f * bend);
      p.pelvis_tilt.x = w * 0.15f * bend;
      p.pelvis.y -= w * 0.2f * bend;
      p.pelvis.z -= w * 0.12f * bend;
      // The free arm hangs down rather than swinging back with the bent chest.
      p.arm[kLeft].wrist = hanging_wrist(A, p.spine.x + p.pelvis_tilt.x);
      return p;
    }));
    b.timeline.actions.push_back(custom("help up", d, [=](float t) {
      float u = std::clamp((t - t_up) / (t_done - t_up), 0.0f, 1.0f);
      Pose p = u < 0.5f ? blend(sit, squat, ease_in_out(2.0f * u)) : blend(squat, up, ease_in_out(2.0f * u - 1.0f));
      float w = envelope(t, 0.3f, t_reach - 0.3f, d, 0.8f);
      p.arm[kRight].reach = {0.0f, hand(t, t_up, t_done), (feet_gap - meet) - 0.02f};
      p.arm[kRight].reach_weight = w;
      p.arm[kRight].pole = {0.5f, -1.0f, -0.3f};
      return p;
    }));
    captions = {"one person helps another person stand up from the ground.",
                "a person reaches down and pulls the seated person up by the right hand.",
                "someone sitting on the floor is helped to their feet by another person.",
                "a person offers a hand and helps the other get up."};
  } else {  // circle around each other
    float r = rng.uniform(0.8f, 1.2f), s = rng.uniform(0.35f, 0.55f), d = rng.uniform(3.5f, 6.0f);
    face_to_face(2.0f * r);
    float dir = rng.chance(0.5f) ? 1.0f : -1.0f;
    for (Person* p : {&a, &b}) {
      GaitParams g;
      g.period = 1.0f, g.stance = 0.6f, g.stance_width = 0.05f, g.arm_swing = 0.04f, g.step_height = 0.05f;
      g.phase_offset = rng.uniform();
      const float vx = dir * s, yaw = -vx / r, ramp = 0.6f;
      auto activity = [d, ramp](float t) { return std::min(ease_in_out(t / ramp), ease_in_out((d - t) / ramp)); };
      auto path = std::make_shared<const BodyPath>([vx, activity](float t) { return activity(t) * glm::vec3(vx, 0, 0); },
                                                   [yaw, activity](float t) { return activity(t) * yaw; }, -1.0f, d + 2.0f);
      Action c = custom(kind, d, gait_controller(p->body, g, path, activity));
      Pose gp = guard_pose(p->body);
      auto base = c.pose;
      bool fists = rng.chance(0.5f);
      if (fists)
        c.pose = [base, gp, d](float t) {
          Pose q = base(t);
          float w = envelope(t, 0.0f, 0.5f, d, 0.5f);
          for (int i = 0; i < 2; ++i) q.arm[i].wrist = arc_mix(q.arm[i].wrist, gp.arm[i].wrist, w);
          return q;
        };
      p->timeline.actions.push_back(c);
    }
    captions = {"two people circle around each other.", "two people face each other and move around in a circle.",
                "two people sidestep in a circle, keeping their eyes on each other.", "two people slowly circle each other."};
  }

  float duration = std::clamp(std::max(a.timeline.duration(), b.timeline.duration()) + 0.3f, 2.0f, 10.0f);
  pad_to(a, duration, rng);
  pad_to(b, duration, rng);
  const int frames = frame_count(duration, fps);
  PairScene scene;
  scene.interaction = kind;
  for (Person* p : {&a, &b}) {
    auto poses = sample_timeline(p->timeline, fps, frames);
    scene.people.push_back(integrate_motion(p->body, poses, fps, p->origin, p->heading));
    std::vector<ActionSegment> segs;
    float t = 0.0f;
    for (const auto& act : p->timeline.actions) {
      if (!act.phrases.empty() || act.name != "idle") segs.push_back({act.name, act.side, t, std::min(t + act.duration, duration)});
      t += act.duration;
    }
    scene.segments.push_back(segs);
  }
  scene.captions = scene_captions(captions, rng, std::min<int>(4, static_cast<int>(captions.size())));
  return scene;
}

}  // namespace umf
