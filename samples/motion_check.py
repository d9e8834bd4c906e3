#!/usr/bin/env python3
"""How good is the generated motion, and does it do every action the prompt
names? Generates the prompts of samples/prompts/motion_quality.json with
several seeds through `umf generate` and measures the joints alone:

  locomotion  gait figures (umf.motion_quality: foot skating, ankle swing,
              foot lift, cadence, ...) beside those of real corpus clips of
              walking, jogging and running (--corpus);
  compound    two actions named in order, each detected on the joints;
  groups      3-10 people doing one collective action, and nobody overlapping;
  pairs       a handshake, a hug or a high five (contact between two people);
and, everywhere, pops (a frame whose jerk stands > 3x above the clip's own).

    python3 samples/motion_check.py [--model FILE] [--seeds 5 | --seeds 1,4,9] [--corpus DIR]
        [--set locomotion,compound,groups,pairs] [--quick] [--json out.json] [--umf build/bin/umf]
        [--generate-args "--guidance 2"]

DIR is a corpus written by `umf data synth` (its humanml3d/ clips are read).
Prints one line per prompt with the pass rate of each action over seeds (and
over people), then a summary of the targets. --quick runs the first prompt of
each set with 2 seeds. The detectors need numpy only; the gait figures need
the built module (build/python/umf).
"""
import argparse
import json
import pathlib
import re
import shlex
import subprocess
import sys
import tempfile
from collections import namedtuple

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
PROMPTS = ROOT / "samples" / "prompts" / "motion_quality.json"
SET_NAMES = ("locomotion", "compound", "groups", "pairs")
J = {name: i for i, name in enumerate([
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist"])}
CORPUS_FPS = 20.0

# Thresholds (metres, seconds, shares of frames).
WALK_TRAVEL_M = 1.0        # pelvis this far from where it started
RUN_SPEED_M_S = 1.8        # mean horizontal pelvis speed over the fastest window
RUN_WINDOW_S = 2.0         # (the whole clip when shorter)
HAND_UP_SHARE = 0.10       # wave / raise_hands: share of frames with the hand(s) up
CLAP_MEET_M = 0.12         # wrists this close count as a clap...
CLAP_APART_M = 0.25        # ...once they have been this far apart since the last one
CLAP_MEETINGS = 2
CLAP_AHEAD_M = 0.05        # the wrists' midpoint ahead of spine3 (in front of the chest)
KICK_RISE_M = 0.35         # ankle above its start height
KICK_AHEAD_M = 0.10        # ankle ahead of the pelvis along the facing
JUMP_RISE_M = 0.10         # pelvis above its standing height
FOOT_OFF_M = 0.05          # an ankle this far above its start height is off the ground
FOOT_DOWN_M = 0.10         # an ankle within this of its start height is on the ground
SIT_RATIO = 0.70           # pelvis below this share of its start height
CROUCH_RATIO = 0.75
TURN_DEG = 120.0           # facing away from the start facing
BOW_DROP_M = 0.15          # neck lowered relative to the pelvis
BOW_LEAN_M = 0.10          # neck ahead of the pelvis along the facing
HANDSHAKE_M = 0.15         # right wrists
HUG_PELVIS_M = 0.45        # pelvises (horizontal)
HUG_REACH_M = 0.25         # a wrist of each person to the other's spine3
HIGH_FIVE_M = 0.20         # raised wrists of the two people
POP_RATIO = 3.0            # jerk_peak_ratio above this is a pop
OVERLAP_M = 0.30           # pelvises (horizontal) closer than this overlap

# Targets of the summary.
SKATING_MAX_RATIO = 1.5    # generated skating / corpus skating
SWING_MIN_SHARE = 0.70     # generated ankle swing / corpus ankle swing
LIFT_MIN_SHARE = 0.70      # generated foot lift / corpus foot lift
COMPOUND_MIN_RATE = 0.80
GROUP_MIN_SHARE = 0.75
PAIR_MIN_RATE = 0.85

GAIT_KEYS = ("skating_ratio", "ankle_swing_m", "ankle_gap_m", "cadence_hz", "foot_lift_m", "stance_foot_speed_m_s",
             "body_speed_m_s", "travel_m", "jerk_peak_ratio", "jerk_peak_frame")
LOCOMOTION_CAPTION = re.compile(r"\b(walk|jog|run)", re.IGNORECASE)

# value: the detector's main measure; passed: the verdict, with its side conditions;
# frame: the first frame where the whole condition holds (None if never).
Found = namedtuple("Found", "value passed frame")


# ---------------------------------------------------------------- geometry

def first_frame(mask):
    hits = np.flatnonzero(mask)
    return int(hits[0]) if len(hits) else None


def found(value, mask):
    frame = first_frame(mask)
    return Found(float(value), frame is not None, frame)


def start_height(p, joint):
    return float(np.median(p[:5, J[joint], 1]))


def height(p, joint):
    return p[:, J[joint], 1]


def ground_xz(x):
    return x[..., [0, 2]]


def facings(p):
    """Unit horizontal facing per frame [T, 2] (x, z), from the hips and shoulders (+z for the SMPL rest pose)."""
    across = (p[:, J["right_hip"]] - p[:, J["left_hip"]]) + (p[:, J["right_shoulder"]] - p[:, J["left_shoulder"]])
    forward = np.cross([0.0, 1.0, 0.0], across)
    flat = ground_xz(forward)
    return flat / (np.linalg.norm(flat, axis=1, keepdims=True) + 1e-9)


def ahead_of_pelvis(p, joint):
    """How far a joint is ahead of the pelvis along the body's facing, per frame."""
    offset = ground_xz(p[:, J[joint]] - p[:, J["pelvis"]])
    return np.sum(offset * facings(p), axis=1)


def pelvis_speeds(p, fps):
    return np.linalg.norm(np.diff(ground_xz(p[:, J["pelvis"]]), axis=0), axis=1) * fps


def headings_deg(p):
    f = facings(p)
    return np.degrees(np.unwrap(np.arctan2(f[:, 0], f[:, 1])))


# ---------------------------------------------------------------- one person's actions

def detect_walk(p, fps):
    """The pelvis gets more than WALK_TRAVEL_M from where it started (any direction)."""
    travel = np.linalg.norm(ground_xz(p[:, J["pelvis"]] - p[0, J["pelvis"]]), axis=1)
    return found(travel.max(), travel > WALK_TRAVEL_M)


def detect_run(p, fps):
    """Mean horizontal pelvis speed over the fastest RUN_WINDOW_S above RUN_SPEED_M_S."""
    speeds = pelvis_speeds(p, fps)
    if len(speeds) == 0:
        return Found(0.0, False, None)
    n = int(np.clip(round(RUN_WINDOW_S * fps), 1, len(speeds)))
    window_means = np.convolve(speeds, np.ones(n) / n, mode="valid")
    return found(window_means.max(), window_means > RUN_SPEED_M_S)


def wrist_up(p, side):
    return height(p, f"{side}_wrist") > height(p, f"{side}_shoulder")


def detect_wave_side(side):
    def detect(p, fps):
        """The named wrist above its shoulder for at least HAND_UP_SHARE of the frames."""
        up = wrist_up(p, side)
        share = float(np.mean(up))
        return Found(share, share >= HAND_UP_SHARE, first_frame(up) if share >= HAND_UP_SHARE else None)
    detect.__name__ = f"detect_wave_{side}"
    return detect


detect_wave_left = detect_wave_side("left")
detect_wave_right = detect_wave_side("right")


def detect_wave(p, fps):
    """Either wrist above its shoulder for at least HAND_UP_SHARE of the frames."""
    return max(detect_wave_left(p, fps), detect_wave_right(p, fps), key=lambda f: f.value)


def detect_raise_hands(p, fps):
    """Both wrists above the head together for at least HAND_UP_SHARE of the frames."""
    up = (height(p, "left_wrist") > height(p, "head")) & (height(p, "right_wrist") > height(p, "head"))
    share = float(np.mean(up))
    return Found(share, share >= HAND_UP_SHARE, first_frame(up) if share >= HAND_UP_SHARE else None)


def hands_in_front_of_chest(p):
    middle = 0.5 * (p[:, J["left_wrist"]] + p[:, J["right_wrist"]])
    ahead = np.sum(ground_xz(middle - p[:, J["spine3"]]) * facings(p), axis=1)
    return (ahead > CLAP_AHEAD_M) & (middle[:, 1] > height(p, "pelvis"))


def clap_frames(p):
    """Frames where the wrists meet (< CLAP_MEET_M, in front of the chest) after being > CLAP_APART_M apart."""
    gap = np.linalg.norm(p[:, J["left_wrist"]] - p[:, J["right_wrist"]], axis=1)
    front = hands_in_front_of_chest(p)
    meetings, armed = [], True
    for t in range(len(p)):
        if armed and gap[t] < CLAP_MEET_M and front[t]:
            meetings.append(t)
            armed = False
        elif not armed and gap[t] > CLAP_APART_M:
            armed = True
    return meetings


def detect_clap(p, fps):
    """At least CLAP_MEETINGS meetings of the wrists (value: how many)."""
    meetings = clap_frames(p)
    passed = len(meetings) >= CLAP_MEETINGS
    return Found(float(len(meetings)), passed, meetings[0] if passed else None)


def detect_kick_side(side):
    def detect(p, fps):
        """The named ankle > KICK_RISE_M above its start height and > KICK_AHEAD_M ahead of the pelvis (value: rise)."""
        rise = height(p, f"{side}_ankle") - start_height(p, f"{side}_ankle")
        return found(rise.max(), (rise > KICK_RISE_M) & (ahead_of_pelvis(p, f"{side}_ankle") > KICK_AHEAD_M))
    detect.__name__ = f"detect_kick_{side}"
    return detect


detect_kick_left = detect_kick_side("left")
detect_kick_right = detect_kick_side("right")


def ankles_off_ground(p):
    return ((height(p, "left_ankle") - start_height(p, "left_ankle") > FOOT_OFF_M)
            & (height(p, "right_ankle") - start_height(p, "right_ankle") > FOOT_OFF_M))


def ankles_on_ground(p):
    return ((height(p, "left_ankle") - start_height(p, "left_ankle") < FOOT_DOWN_M)
            & (height(p, "right_ankle") - start_height(p, "right_ankle") < FOOT_DOWN_M))


def detect_jump(p, fps):
    """Pelvis > JUMP_RISE_M above its standing (start) height with both ankles off the ground (value: rise)."""
    rise = height(p, "pelvis") - start_height(p, "pelvis")
    return found(rise.max(), (rise > JUMP_RISE_M) & ankles_off_ground(p))


def pelvis_ratio(p):
    return height(p, "pelvis") / max(start_height(p, "pelvis"), 1e-6)


def detect_sit(p, fps):
    """Pelvis below SIT_RATIO of its start height (value: lowest ratio)."""
    ratio = pelvis_ratio(p)
    return found(ratio.min(), ratio < SIT_RATIO)


def detect_crouch(p, fps):
    """Pelvis below CROUCH_RATIO of its start height with both ankles on the ground (value: lowest ratio)."""
    ratio = pelvis_ratio(p)
    return found(ratio.min(), (ratio < CROUCH_RATIO) & ankles_on_ground(p))


def detect_turn(p, fps):
    """Facing more than TURN_DEG away from the start facing (value: degrees)."""
    headings = headings_deg(p)
    away = np.abs(headings - np.median(headings[:5]))
    return found(away.max(), away > TURN_DEG)


def detect_bow(p, fps):
    """Neck > BOW_DROP_M lower relative to the pelvis than at the start, and > BOW_LEAN_M ahead of it (value: drop)."""
    above = height(p, "neck") - height(p, "pelvis")
    drop = np.median(above[:5]) - above
    return found(drop.max(), (drop > BOW_DROP_M) & (ahead_of_pelvis(p, "neck") > BOW_LEAN_M))


PERSON_DETECTORS = {
    "walk": detect_walk, "run": detect_run, "wave": detect_wave, "wave_left": detect_wave_left,
    "wave_right": detect_wave_right, "clap": detect_clap, "kick_left": detect_kick_left,
    "kick_right": detect_kick_right, "jump": detect_jump, "sit": detect_sit, "turn": detect_turn,
    "bow": detect_bow, "crouch": detect_crouch, "raise_hands": detect_raise_hands}


# ---------------------------------------------------------------- two people's actions

def joint_distance(a, b, joint_a, joint_b):
    return np.linalg.norm(a[:, J[joint_a]] - b[:, J[joint_b]], axis=1)


def pelvis_gap(a, b):
    return np.linalg.norm(ground_xz(a[:, J["pelvis"]] - b[:, J["pelvis"]]), axis=1)


def detect_handshake(a, b, fps):
    """Right wrists within HANDSHAKE_M (value: closest distance)."""
    gap = joint_distance(a, b, "right_wrist", "right_wrist")
    return found(gap.min(), gap < HANDSHAKE_M)


def reach_to_back(a, b):
    """Per frame, the distance from a's nearer wrist to b's spine3."""
    return np.minimum(joint_distance(a, b, "left_wrist", "spine3"), joint_distance(a, b, "right_wrist", "spine3"))


def detect_hug(a, b, fps):
    """Pelvises within HUG_PELVIS_M and a wrist of each within HUG_REACH_M of the other's spine3
    (value: the closest both reach at once)."""
    reach = np.maximum(reach_to_back(a, b), reach_to_back(b, a))
    return found(reach.min(), (pelvis_gap(a, b) < HUG_PELVIS_M) & (reach < HUG_REACH_M))


def detect_high_five(a, b, fps):
    """A wrist of each above its shoulder, the two within HIGH_FIVE_M (value: closest wrists of the two)."""
    closest, mask = np.inf, np.zeros(len(a), dtype=bool)
    for side_a in ("left", "right"):
        for side_b in ("left", "right"):
            gap = joint_distance(a, b, f"{side_a}_wrist", f"{side_b}_wrist")
            closest = min(closest, float(gap.min()))
            mask |= wrist_up(a, side_a) & wrist_up(b, side_b) & (gap < HIGH_FIVE_M)
    return found(closest, mask)


PAIR_DETECTORS = {"handshake": detect_handshake, "hug": detect_hug, "high_five": detect_high_five}


def min_pelvis_distance(agents):
    """Closest horizontal pelvis distance between any two people (None for one person)."""
    gaps = [float(pelvis_gap(agents[i], agents[k]).min())
            for i in range(len(agents)) for k in range(i + 1, len(agents))]
    return min(gaps) if gaps else None


def overlaps(agents):
    closest = min_pelvis_distance(agents)
    return closest is not None and closest < OVERLAP_M


# ---------------------------------------------------------------- gait figures

_UMF = None


def umf_module():
    global _UMF
    if _UMF is None:
        sys.path.insert(0, str(ROOT / "build" / "python"))
        try:
            import umf
        except ImportError as error:
            sys.exit(f"the umf Python module is needed for the gait figures (build it first): {error}")
        if not hasattr(umf, "motion_quality"):
            sys.exit(f"{umf.__file__} has no motion_quality: rebuild the module")
        _UMF = umf
    return _UMF


def gait_figures(p, fps):
    """umf.motion_quality on one person's joints [T, 22, 3]."""
    figures = umf_module().motion_quality(np.ascontiguousarray(p, dtype=np.float32), float(fps))
    return {key: float(figures[key]) for key in GAIT_KEYS}


def has_pop(figures):
    return figures["jerk_peak_ratio"] > POP_RATIO


def mean_figures(figure_list):
    if not figure_list:
        return {}
    return {key: float(np.mean([f[key] for f in figure_list])) for key in GAIT_KEYS}


# ---------------------------------------------------------------- corpus

def locomotion_caption(lines):
    """The first `caption#tokens#start#end` line whose caption mentions walking, jogging or running."""
    for line in lines:
        fields = line.strip().rsplit("#", 3)
        if len(fields) == 4 and LOCOMOTION_CAPTION.search(fields[0]):
            return fields
    return None


def caption_span(joints, start, end, fps=CORPUS_FPS):
    """The caption's [start, end] seconds of the clip (the whole clip when end is 0)."""
    if end <= 0:
        return joints
    return joints[int(round(start * fps)):int(round(end * fps))]


def corpus_clips(corpus, limit=40):
    """Up to `limit` real clips [T, 22, 3] of walking, jogging or running from DIR/humanml3d."""
    root = pathlib.Path(corpus) / "humanml3d"
    clips = []
    for text in sorted((root / "texts").glob("*.txt")):
        fields = locomotion_caption(text.read_text().splitlines())
        path = root / "new_joints" / (text.stem + ".npy")
        if fields is None or not path.exists():
            continue
        joints = np.load(path)
        if joints.ndim != 3 or joints.shape[1:] != (22, 3):
            continue
        joints = caption_span(joints, float(fields[2] or 0), float(fields[3] or 0))
        if len(joints) >= 6 and np.isfinite(joints).all():
            clips.append(joints.astype(np.float32))
        if len(clips) == limit:
            break
    return clips


def corpus_figures(corpus):
    clips = corpus_clips(corpus)
    if not clips:
        sys.exit(f"no walking, jogging or running clips in {corpus}/humanml3d")
    return {"clips": len(clips), "figures": mean_figures([gait_figures(c, CORPUS_FPS) for c in clips])}


def compared_with_corpus(figures, real):
    """Skating as a multiple of the corpus's, ankle swing and foot lift as shares of the corpus's."""
    def share(key):
        return figures[key] / real[key] if real[key] > 0 else (1.0 if figures[key] == 0 else float("inf"))
    return {"skating_x": share("skating_ratio"), "ankle_swing_share": share("ankle_swing_m"),
            "foot_lift_share": share("foot_lift_m")}


# ---------------------------------------------------------------- one scene

def person_actions(entry):
    return [a for a in entry["actions"] if a in PERSON_DETECTORS]


def pair_actions(entry):
    return [a for a in entry["actions"] if a in PAIR_DETECTORS]


def measure_scene(entry, agents, fps, gait=gait_figures):
    """Every figure of one generated scene; gait=None skips the gait figures."""
    people = []
    for p in agents:
        actions = {name: PERSON_DETECTORS[name](p, fps)._asdict() for name in person_actions(entry)}
        people.append({"actions": actions, "gait": gait(p, fps) if gait else None})
    pairs = {name: PAIR_DETECTORS[name](agents[0], agents[1], fps)._asdict()
             for name in pair_actions(entry) if len(agents) >= 2}
    return {"people": people, "pair": pairs, "min_pelvis_distance_m": min_pelvis_distance(agents),
            "overlap": overlaps(agents)}


def in_order(actions, names):
    """Every named action detected, their first frames in the prompt's order."""
    frames = [actions[n]["frame"] for n in names]
    return all(f is not None for f in frames) and all(a <= b for a, b in zip(frames, frames[1:]))


def person_pass_rate(records, name):
    """Share of (seed, person) where the action was detected."""
    outcomes = [person["actions"][name]["passed"] for r in records for person in r["people"]]
    return float(np.mean(outcomes)) if outcomes else 0.0


def pair_pass_rate(records, name):
    """Share of seeds where the first two people did the action."""
    outcomes = [r["pair"][name]["passed"] for r in records if name in r["pair"]]
    return float(np.mean(outcomes)) if outcomes else 0.0


def people_share(record, name):
    return float(np.mean([person["actions"][name]["passed"] for person in record["people"]]))


def summarize_prompt(set_name, entry, records):
    """Pass rates over seeds (and people) and mean gait figures of one prompt."""
    summary = {"set": set_name, **entry, "seeds": len(records)}
    summary["action_rates"] = {n: person_pass_rate(records, n) for n in person_actions(entry)}
    summary["action_rates"].update({n: pair_pass_rate(records, n) for n in pair_actions(entry)})
    if set_name == "compound":
        names = person_actions(entry)
        summary["order_rate"] = float(np.mean([in_order(p["actions"], names) for r in records for p in r["people"]]))
    if set_name == "groups":
        shares = [min(people_share(r, n) for n in person_actions(entry)) for r in records]
        summary["people_share_mean"] = float(np.mean(shares))
        summary["scenes_meeting"] = sum(s >= GROUP_MIN_SHARE and not r["overlap"] for s, r in zip(shares, records))
    figures = [p["gait"] for r in records for p in r["people"] if p["gait"]]
    summary["gait"] = mean_figures(figures)
    summary["pops"] = sum(has_pop(f) for f in figures)
    summary["jerk_peak_ratio_max"] = max((f["jerk_peak_ratio"] for f in figures), default=0.0)
    summary["overlap_seeds"] = sum(r["overlap"] for r in records)
    summary["records"] = records
    return summary


# ---------------------------------------------------------------- generation

def load_scene(path):
    scene = json.loads(pathlib.Path(path).read_text())
    return [np.array(a["positions"], dtype=np.float64) for a in scene["agents"]], float(scene["fps"])


def generate(args, entry, seed, out):
    cmd = [args.umf, "generate", "--prompt", entry["prompt"], "--agents", str(entry["agents"]),
           "--seconds", str(entry["seconds"]), "--seed", str(seed), "--out", str(out), "--quiet"]
    if args.model:
        cmd += ["--model", args.model]
    cmd += shlex.split(args.generate_args)
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"umf generate failed for '{entry['prompt']}' (seed {seed}): {done.stderr}")
    return load_scene(out)


def run_prompt(args, set_name, entry, seeds, tmp):
    records = []
    for seed in seeds:
        agents, fps = generate(args, entry, seed, pathlib.Path(tmp) / "scene.json")
        records.append({"seed": seed, **measure_scene(entry, agents, fps)})
    return summarize_prompt(set_name, entry, records)


# ---------------------------------------------------------------- printing and targets

def rates_text(summary):
    text = "  ".join(f"{name} {rate * 100:3.0f}%" for name, rate in summary["action_rates"].items())
    if "order_rate" in summary:
        text += f"  in order {summary['order_rate'] * 100:3.0f}%"
    if "people_share_mean" in summary:
        text += (f"  people {summary['people_share_mean'] * 100:3.0f}%, "
                 f"{summary['scenes_meeting']}/{summary['seeds']} scenes")
    return text


def gait_text(figures, real=None):
    text = (f"skate {figures['skating_ratio']:.3f}  swing {figures['ankle_swing_m']:.2f} m  "
            f"lift {figures['foot_lift_m']:.2f} m  cadence {figures['cadence_hz']:.2f} Hz  "
            f"speed {figures['body_speed_m_s']:.2f} m/s")
    if real:
        c = compared_with_corpus(figures, real)
        text += (f"  | vs corpus: skate x{c['skating_x']:.2f}  swing {c['ankle_swing_share'] * 100:.0f}%  "
                 f"lift {c['foot_lift_share'] * 100:.0f}%")
    return text


def print_prompt(summary, real=None):
    extra = f"  overlap {summary['overlap_seeds']}/{summary['seeds']}" if summary["agents"] > 1 else ""
    print(f"[{summary['set']}] {summary['prompt']!r} ({summary['agents']}): {rates_text(summary)}"
          f"  pops {summary['pops']}{extra}")
    if summary["set"] == "locomotion" and summary["gait"]:
        print(f"    {gait_text(summary['gait'], real)}")


def shortfalls(short):
    return "; short: " + "; ".join(short) if short else ""


def target(name, passed, detail):
    return {"target": name, "passed": passed, "detail": detail}


def locomotion_targets(summaries, corpus):
    figures = mean_figures([s["gait"] for s in summaries if s["gait"]])
    if not figures:
        return []
    if corpus is None:
        return [target("locomotion vs corpus", None, "no --corpus; generated: " + gait_text(figures))]
    c = compared_with_corpus(figures, corpus["figures"])
    real = corpus["figures"]
    return [
        target(f"locomotion skating <= {SKATING_MAX_RATIO}x corpus", c["skating_x"] <= SKATING_MAX_RATIO,
               f"{figures['skating_ratio']:.3f} vs {real['skating_ratio']:.3f} (x{c['skating_x']:.2f})"),
        target(f"locomotion ankle swing >= {SWING_MIN_SHARE:.0%} of corpus", c["ankle_swing_share"] >= SWING_MIN_SHARE,
               f"{figures['ankle_swing_m']:.3f} vs {real['ankle_swing_m']:.3f} m ({c['ankle_swing_share']:.0%})"),
        target(f"locomotion foot lift >= {LIFT_MIN_SHARE:.0%} of corpus", c["foot_lift_share"] >= LIFT_MIN_SHARE,
               f"{figures['foot_lift_m']:.3f} vs {real['foot_lift_m']:.3f} m ({c['foot_lift_share']:.0%})")]


def compound_targets(summaries):
    rates = [(s["prompt"], n, r) for s in summaries for n, r in s["action_rates"].items()]
    if not rates:
        return []
    short = [f"{p!r}: {n} {r:.0%}" for p, n, r in rates if r < COMPOUND_MIN_RATE]
    met = len(rates) - len(short)
    return [target(f"compound: each named action in >= {COMPOUND_MIN_RATE:.0%} of seeds", not short,
                   f"{met}/{len(rates)} prompt actions" + shortfalls(short))]


def group_targets(summaries):
    if not summaries:
        return []
    short = [f"{s['prompt']!r}: {s['people_share_mean']:.0%} of people, overlap in {s['overlap_seeds']}"
             for s in summaries if s["people_share_mean"] < GROUP_MIN_SHARE or s["overlap_seeds"]]
    return [target(f"groups: >= {GROUP_MIN_SHARE:.0%} of people do the action, nobody overlaps", not short,
                   f"{len(summaries) - len(short)}/{len(summaries)} prompts" + shortfalls(short))]


def pair_targets(summaries):
    rates = [(s["prompt"], n, r) for s in summaries for n, r in s["action_rates"].items()]
    if not rates:
        return []
    short = [f"{p!r}: {n} {r:.0%}" for p, n, r in rates if r < PAIR_MIN_RATE]
    return [target(f"pairs: contact in >= {PAIR_MIN_RATE:.0%} of seeds", not short,
                   f"{len(rates) - len(short)}/{len(rates)} prompts" + shortfalls(short))]


def pop_targets(summaries):
    clips = sum(s["seeds"] * s["agents"] for s in summaries)
    pops = sum(s["pops"] for s in summaries)
    worst = max((s["jerk_peak_ratio_max"] for s in summaries), default=0.0)
    return [target(f"no pops (jerk peak ratio <= {POP_RATIO:g})", pops == 0,
                   f"{pops} of {clips} person-clips pop; largest ratio {worst:.2f}")]


def targets(summaries, corpus):
    by_set = {name: [s for s in summaries if s["set"] == name] for name in SET_NAMES}
    return (locomotion_targets(by_set["locomotion"], corpus) + compound_targets(by_set["compound"])
            + group_targets(by_set["groups"]) + pair_targets(by_set["pairs"]) + pop_targets(summaries))


def print_targets(results):
    print("\ntargets:")
    for t in results:
        mark = "n/a " if t["passed"] is None else "PASS" if t["passed"] else "FAIL"
        print(f"  {mark}  {t['target']}: {t['detail']}")


# ---------------------------------------------------------------- command line

def load_prompts(path=PROMPTS):
    return json.loads(pathlib.Path(path).read_text())


def chosen_sets(text):
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in SET_NAMES]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown set(s) {unknown}; choose from {', '.join(SET_NAMES)}")
    return names


def seed_list(text):
    """'5' -> 1..5; '1,4,9' -> those seeds."""
    if "," in text:
        return [int(s) for s in text.split(",") if s.strip()]
    return list(range(1, int(text) + 1))


def selected_prompts(prompts, sets, quick):
    return [(name, entry) for name in sets for entry in prompts.get(name, [])[:1 if quick else None]]


def run(args):
    seeds = [1, 2] if args.quick else args.seeds
    chosen = selected_prompts(load_prompts(args.prompts), args.set, args.quick)
    umf_module()
    corpus = corpus_figures(args.corpus) if args.corpus and "locomotion" in args.set else None
    if corpus:
        print(f"corpus: {corpus['clips']} walking/jogging/running clips: {gait_text(corpus['figures'])}")
    summaries = []
    with tempfile.TemporaryDirectory() as tmp:
        for set_name, entry in chosen:
            summaries.append(run_prompt(args, set_name, entry, seeds, tmp))
            print_prompt(summaries[-1], corpus["figures"] if corpus else None)
    results = targets(summaries, corpus)
    print_targets(results)
    if args.json:
        report = {"seeds": seeds, "model": args.model, "corpus": corpus, "prompts": summaries, "targets": results}
        pathlib.Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--umf", default=str(ROOT / "build" / "bin" / "umf"))
    parser.add_argument("--model", help="passed to umf generate --model (default: the binary's default model)")
    parser.add_argument("--seeds", type=seed_list, default=seed_list("5"), help="N (seeds 1..N) or a list 1,4,9")
    parser.add_argument("--set", type=chosen_sets, default=list(SET_NAMES),
                        help="comma-separated: " + ",".join(SET_NAMES))
    parser.add_argument("--corpus", help="a `umf data synth` corpus: real locomotion to compare the gait with")
    parser.add_argument("--quick", action="store_true", help="the first prompt of each set, seeds 1 and 2")
    parser.add_argument("--json", help="write every figure here")
    parser.add_argument("--prompts", default=str(PROMPTS), help="the prompt file")
    parser.add_argument("--generate-args", default="", help="more options for umf generate, e.g. \"--guidance 2\"")
    run(parser.parse_args())


if __name__ == "__main__":
    main()
