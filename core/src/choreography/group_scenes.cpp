// Group scenes of 3 to 10 people: formations placed so that neighbours stay
// a body width or more apart, and a pair joined by newcomers who walk up to
// it and then act ("two people shake hands, then a third walks up and waves").
#include <algorithm>
#include <cmath>

#include "choreography_detail.h"
#include "umf/core/error.h"

namespace umf {

const std::vector<std::string>& group_activity_names() {
  static const std::vector<std::string> names = {"walk together", "stand in a circle", "surround one person", "line up",
                                                 "dance in a group", "join a pair", "clap together", "wave together",
                                                 "bow together", "jump together"};
  return names;
}

namespace {

// Holds the last frame until the motion has `frames` frames.
void hold_last_frame(RotationMotion& m, int frames) {
  while (m.num_frames() < frames) {
    m.root_positions.push_back(m.root_positions.back());
    m.rotations.push_back(m.rotations.back());
  }
}

// Angle a of a ground direction in the choreography's convention, where
// heading a faces (sin a, 0, cos a).
float ground_angle(const glm::vec3& d) { return std::atan2(d.x, d.z); }

std::string without_full_stop(std::string s) {
  while (!s.empty() && (s.back() == '.' || s.back() == ' ')) s.pop_back();
  return s;
}

// Everyone of a group doing one action ("five people stand in a circle and
// clap"): the single action each person does, and the scene's captions.
struct CollectiveAction {
  const char* activity;
  const char* action;
  std::vector<std::string> (*captions)(const std::string& count);
};

const std::vector<CollectiveAction>& collective_actions() {
  static const std::vector<CollectiveAction> all = {
      {"clap together", "clap",
       [](const std::string& n) {
         return std::vector<std::string>{"a group of " + n + " people clap together.",
                                         n + " people stand in a circle and clap their hands.",
                                         "everyone in the group claps.", "a crowd of people applaud together.",
                                         "several people clap their hands at the same time."};
       }},
      {"wave together", "wave",
       [](const std::string& n) {
         return std::vector<std::string>{"a group of " + n + " people wave together.",
                                         n + " people stand in a circle and wave.",
                                         "everyone in the group raises a hand and waves.",
                                         "several people wave their hands at the same time."};
       }},
      {"bow together", "bow",
       [](const std::string& n) {
         return std::vector<std::string>{"a group of " + n + " people bow together.", n + " people bow at the same time.",
                                         "everyone in the group bends forward in a bow.",
                                         "several people take a bow together."};
       }},
      {"jump together", "jump in place",
       [](const std::string& n) {
         return std::vector<std::string>{"a group of " + n + " people jump together.",
                                         n + " people jump up at the same time.", "everyone in the group jumps in place.",
                                         "several people jump up and down together."};
       }},
  };
  return all;
}

const CollectiveAction* collective_action(const std::string& activity) {
  for (const auto& c : collective_actions())
    if (activity == c.activity) return &c;
  return nullptr;
}

// A pair interacts face to face; newcomers (one or two) wait, walk up to the
// pair from its side, stop about a metre from it and do one thing there.
GroupScene join_pair_scene(choreo::Rng& rng, float fps, int newcomers) {
  using namespace choreo;
  static const std::vector<std::string> interactions = {"shake hands", "hug", "high five", "wave at each other",
                                                        "bow to each other", "pass an object", "argue",
                                                        "approach and greet"};
  static const std::vector<std::string> arrivals = {"wave", "wave", "wave", "clap", "point", "bow", "idle"};
  PairScene pair = generate_pair_scene(rng.next(), fps, rng.pick(interactions));
  GroupScene scene;
  scene.activity = "join a pair";
  scene.people = pair.people;
  const int pair_frames = pair.people[0].num_frames();
  glm::vec3 a_end = pair.people[0].root_positions.back(), b_end = pair.people[1].root_positions.back();
  glm::vec3 meeting = 0.5f * (a_end + b_end), axis = b_end - a_end;
  meeting.y = axis.y = 0.0f;
  axis = glm::length(axis) > 1e-3f ? glm::normalize(axis) : glm::vec3(1.0f, 0.0f, 0.0f);
  const glm::vec3 side(axis.z, 0.0f, -axis.x);  // across the pair's axis, to the first person's left

  std::vector<RotationMotion> arrived;
  std::vector<std::string> phrases;
  // The first newcomer always comes from the first person's left, a second
  // one from the other side. Which side is then a function of the pair, as
  // S-Flow sees it: with a coin-flip side the flow, which starts from the
  // pair's own latent, learns the average of the two and starts the newcomer
  // between them.
  for (int k = 0; k < newcomers; ++k) {
    Body body = make_body(make_skeleton(random_proportions(rng)));
    const glm::vec3 dir = (k == 0 ? 1.0f : -1.0f) * side;
    const float approach = ground_angle(dir) + rng.uniform(-0.5f, 0.5f);
    const glm::vec3 out_dir(std::sin(approach), 0.0f, std::cos(approach));
    Timeline t;
    t.actions.push_back(make_idle(body, rng, rng.uniform(0.5f, 2.0f) + 0.6f * k));
    t.actions.push_back(make_walk(body, rng, rng.uniform(0.9f, 1.25f), rng.uniform(1.8f, 2.6f)));
    Action act = make_single_action(rng.pick(arrivals), body, rng);
    phrases.push_back(act.phrases.empty() ? "" : rng.pick(act.phrases));
    t.actions.push_back(make_idle(body, rng, 0.2f));
    t.actions.push_back(act);
    const float seconds = std::min(10.0f, std::max(t.duration() + 0.3f, pair_frames / fps));
    const int frames = frame_count(seconds, fps);
    float rest = seconds - t.duration();
    if (rest > 0.05f) t.actions.push_back(make_idle(body, rng, rest));
    RotationMotion m = integrate_motion(body, sample_timeline(t, fps, frames), fps, glm::vec3(0.0f), approach + kPi);
    // Moved so that the walk ends where the newcomer stands beside the pair.
    glm::vec3 stop = meeting + rng.uniform(1.0f, 1.35f) * out_dir, end = m.root_positions.back();
    place_motion(m, 0.0f, glm::vec3(stop.x - end.x, 0.0f, stop.z - end.z));
    arrived.push_back(std::move(m));
  }
  int frames = pair_frames;
  for (const auto& m : arrived) frames = std::max(frames, m.num_frames());
  for (auto& m : scene.people) hold_last_frame(m, frames);
  for (auto& m : arrived) {
    hold_last_frame(m, frames);
    scene.people.push_back(std::move(m));
  }

  std::vector<std::string> captions;
  for (const auto& c : pair.captions) {
    const std::string pair_part = without_full_stop(c);
    if (newcomers == 1) {
      const std::string does = phrases[0].empty() ? "" : " and " + phrases[0];
      captions.push_back(pair_part + ", then a third person walks up" + does + ".");
      captions.push_back(pair_part + ". a third person walks over to them" + does + ".");
    } else {
      captions.push_back(pair_part + ", then two more people walk up to them.");
      if (!phrases[0].empty()) captions.push_back(pair_part + ", then two others join them and one " + phrases[0] + ".");
    }
  }
  if (newcomers == 1 && !phrases[0].empty())
    captions.push_back("a person walks up to two people and " + phrases[0] + ".");
  scene.captions = scene_captions(captions, rng, 4);
  return scene;
}

}  // namespace

GroupScene generate_group_scene(uint64_t seed, float fps, const std::string& activity, int people) {
  using namespace choreo;
  const auto& names = group_activity_names();
  if (!activity.empty() && std::find(names.begin(), names.end(), activity) == names.end())
    throw InvalidArgument("unknown group activity '" + activity + "'");
  if (people != 0 && (people < 3 || people > 10)) throw InvalidArgument("a group scene has 3 to 10 people");
  if (!(fps > 0.0f)) throw InvalidArgument("fps must be positive");
  if (activity == "join a pair" && people > 4) throw InvalidArgument("'join a pair' has 3 or 4 people");
  Rng rng(seed);
  // A pair joined by newcomers comes three times as often as each formation:
  // it is the one group scene whose people do different things.
  static const std::vector<std::string> drawn = [&] {
    auto kinds = names;
    kinds.push_back("join a pair");
    kinds.push_back("join a pair");
    return kinds;
  }();
  std::string kind = activity.empty() ? rng.pick(drawn) : activity;
  // A pair with more than two newcomers is not a scene this engine writes.
  if (activity.empty() && people > 4 && kind == "join a pair") kind = names.front();
  if (kind == "join a pair") return join_pair_scene(rng, fps, (people ? people : rng.integer(3, 4)) - 2);
  const int n = people ? people : rng.integer(3, 10);
  const float duration = rng.uniform(4.0f, 8.0f);

  struct Member {
    Body body;
    Timeline timeline;
    glm::vec3 origin{0.0f};
    float heading = 0.0f;
  };
  std::vector<Member> members(static_cast<size_t>(n));
  for (auto& m : members) m.body = make_body(make_skeleton(random_proportions(rng)));

  // People on a circle facing its centre, at least `spacing` apart.
  auto circle = [&](int first, int count, float spacing, float min_radius) {
    float r = std::max(min_radius, spacing * count / (2.0f * kPi));
    float start = rng.uniform(0.0f, 2.0f * kPi);
    for (int k = 0; k < count; ++k) {
      float angle = start + 2.0f * kPi * k / count;
      Member& m = members[static_cast<size_t>(first + k)];
      m.origin = {r * std::sin(angle), 0.0f, r * std::cos(angle)};
      m.heading = angle + kPi;  // facing the centre
    }
  };
  auto standing_actions = [&](Member& m, float d) {
    static const std::vector<std::string> options = {"idle", "look around", "wave", "clap", "point", "idle"};
    std::string name = rng.pick(options);
    Action a = make_single_action(name, m.body, rng);
    m.timeline.actions.push_back(make_idle(m.body, rng, rng.uniform(0.3f, 1.5f)));
    m.timeline.actions.push_back(a);
    float rest = d - m.timeline.duration();
    if (rest > 0.05f) m.timeline.actions.push_back(make_idle(m.body, rng, rest));
  };

  std::vector<std::string> captions;
  const std::string count_word = std::to_string(n);
  if (kind == "walk together") {
    const int per_row = n <= 4 ? n : (n <= 6 ? 3 : 4);
    float s = rng.uniform(0.9f, 1.3f);
    for (int k = 0; k < n; ++k) {
      int row = k / per_row, col = k % per_row;
      int in_row = std::min(per_row, n - row * per_row);
      Member& m = members[static_cast<size_t>(k)];
      m.origin = {(col - 0.5f * (in_row - 1)) * rng.uniform(0.75f, 0.85f), 0.0f, -1.3f * row + rng.uniform(-0.1f, 0.1f)};
      m.timeline.actions.push_back(make_idle(m.body, rng, rng.uniform(0.2f, 0.4f)));
      m.timeline.actions.push_back(make_walk(m.body, rng, s, duration - 0.8f));
    }
    captions = {"a group of " + count_word + " people walk forward together.", count_word + " people walk side by side in a group.",
                "a group of people walk ahead together.", "several people walk together in the same direction.",
                "a crowd walks forward together.", count_word + " people stroll along side by side."};
  } else if (kind == "stand in a circle" || kind == "dance in a group") {
    bool dance = kind == "dance in a group";
    circle(0, n, dance ? 1.1f : 0.85f, dance ? 1.2f : 0.9f);
    Rng shared(rng.next());
    for (auto& m : members) {
      if (dance) {
        Rng copy = shared;
        m.timeline.actions.push_back(make_idle(m.body, rng, 0.3f));
        m.timeline.actions.push_back(make_dance(m.body, copy, duration - 0.6f));
      } else {
        standing_actions(m, duration);
      }
    }
    captions = dance ? std::vector<std::string>{"a group of " + count_word + " people dance together in a circle.",
                                                count_word + " people dance in a group.", "a group of people dance together.",
                                                "several people dance in a circle facing each other.",
                                                "a group of friends dance together."}
                     : std::vector<std::string>{"a group of " + count_word + " people stand in a circle.",
                                                count_word + " people stand in a circle facing each other.",
                                                "a group of people gather in a circle.", "several people stand around in a circle and chat.",
                                                count_word + " people stand together and chat.",
                                                "a group of people stand around and talk."};
  } else if (const CollectiveAction* together = collective_action(kind)) {
    // In a circle or in rows facing one way; each person starts the action
    // within half a second of the others and does it once or twice.
    if (rng.uniform(0.0f, 1.0f) < 0.6f) {
      circle(0, n, 0.9f, 1.0f);
    } else {
      const int per_row = n <= 5 ? n : (n + 1) / 2;
      for (int k = 0; k < n; ++k) {
        const int row = k / per_row, col = k % per_row, in_row = std::min(per_row, n - row * per_row);
        members[static_cast<size_t>(k)].origin = {(col - 0.5f * (in_row - 1)) * 0.9f, 0.0f, -1.3f * row};
      }
    }
    const float start = rng.uniform(0.2f, 1.0f);
    for (auto& m : members) {
      m.timeline.actions.push_back(make_idle(m.body, rng, start + rng.uniform(0.0f, 0.5f)));
      const int times = rng.integer(1, 2);
      for (int k = 0; k < times; ++k) m.timeline.actions.push_back(make_single_action(together->action, m.body, rng));
    }
    captions = together->captions(count_word);
  } else if (kind == "surround one person") {
    circle(1, n - 1, 0.85f, 1.3f);
    members[0].origin = {0.0f, 0.0f, 0.0f};
    members[0].heading = rng.uniform(0.0f, 2.0f * kPi);
    members[0].timeline.actions.push_back(make_idle(members[0].body, rng, 0.5f));
    members[0].timeline.actions.push_back(make_single_action("look around", members[0].body, rng));
    float rest = duration - members[0].timeline.duration();
    if (rest > 0.05f) members[0].timeline.actions.push_back(make_idle(members[0].body, rng, rest));
    for (int k = 1; k < n; ++k) standing_actions(members[static_cast<size_t>(k)], duration);
    captions = {"a group of people surround one person.", std::to_string(n - 1) + " people stand in a circle around one person.",
                "one person stands in the middle while the others gather around.", "several people surround a person in the centre."};
  } else {  // line up
    float spacing = rng.uniform(0.8f, 1.1f);
    for (int k = 0; k < n; ++k) {
      Member& m = members[static_cast<size_t>(k)];
      m.origin = {rng.uniform(-0.05f, 0.05f), 0.0f, -spacing * k};
      standing_actions(m, duration);
    }
    captions = {count_word + " people line up one behind the other.", "a group of people stand in a line.",
                "several people wait in a queue.", "people stand in single file, one behind another.",
                "several people queue up one behind the other."};
  }

  const float total = [&] {
    float d = duration;
    for (const auto& m : members) d = std::max(d, m.timeline.duration());
    return std::min(d, 10.0f);
  }();
  const int frames = frame_count(total, fps);
  GroupScene scene;
  scene.activity = kind;
  for (auto& m : members) {
    float rest = total - m.timeline.duration();
    if (rest > 0.05f) m.timeline.actions.push_back(make_idle(m.body, rng, rest));
    scene.people.push_back(integrate_motion(m.body, sample_timeline(m.timeline, fps, frames), fps, m.origin, m.heading));
  }
  scene.captions = scene_captions(captions, rng, 4);
  return scene;
}

}  // namespace umf
