#!/usr/bin/env python3
"""Does a model do what the prompt says? Generates each prompt with several
seeds through `umf generate` and measures the named action on the joints:
walking moves the body forward, jumping lifts the pelvis, waving raises the
named hand above the shoulder, kicking lifts the named foot, sitting lowers
the pelvis, shaking hands brings two right hands together, a third person
walks up to a pair and raises a hand; people keep apart and stay on the
ground.

    python3 samples/prompt_checks.py --model samples/models/umf-default.umf [--seeds 3] [--set checks|paraphrases|heldout|heldout2|heldout3|heldout4]
        [--json out.json] [--no-keep-apart] [--no-solve]

Prints one line per prompt and check with the pass rate over seeds.
"""
import argparse
import json
import pathlib
import shlex
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
J = {name: i for i, name in enumerate([
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist"])}


def facing(frame):
    across = (frame[J["right_hip"]] - frame[J["left_hip"]]) + (frame[J["right_shoulder"]] - frame[J["left_shoulder"]])
    forward = np.cross([0.0, 1.0, 0.0], across)
    forward[1] = 0.0
    return forward / (np.linalg.norm(forward) + 1e-9)


def forward_travel(p):
    return float(np.dot(p[-1, J["pelvis"]] - p[0, J["pelvis"]], facing(p[0])))


def pelvis_rise(p):
    start = np.median(p[:5, J["pelvis"], 1])
    return float(p[:, J["pelvis"], 1].max() - start)


def pelvis_drop_ratio(p):
    start = np.median(p[:5, J["pelvis"], 1])
    return float(p[:, J["pelvis"], 1].min() / start)


def hand_above_shoulder(p, side):
    wrist, shoulder = p[:, J[f"{side}_wrist"], 1], p[:, J[f"{side}_shoulder"], 1]
    return float(np.mean(wrist > shoulder))


def ankle_lift(p, side):
    return float(p[:, J[f"{side}_ankle"], 1].max() - np.median(p[:5, J[f"{side}_ankle"], 1]))


def ground_offset(p):
    lowest = p[:, [J["left_ankle"], J["right_ankle"], J["left_foot"], J["right_foot"]], 1].min(axis=1)
    return float(np.median(lowest))


def min_pelvis_distance(agents):
    best = np.inf
    for a in range(len(agents)):
        for b in range(a + 1, len(agents)):
            d = np.linalg.norm(agents[a][:, 0, [0, 2]] - agents[b][:, 0, [0, 2]], axis=1)
            best = min(best, float(d.min()))
    return best


def right_hands_distance(agents):
    return float(np.linalg.norm(agents[0][:, J["right_wrist"]] - agents[1][:, J["right_wrist"]], axis=1).min())


def approach_to_first_two(agents):
    """How much closer the third person's pelvis gets to the midpoint of the first two (at the end)."""
    meeting = 0.5 * (agents[0][-1, J["pelvis"], [0, 2]] + agents[1][-1, J["pelvis"], [0, 2]])
    third = agents[2][:, J["pelvis"], [0, 2]]
    return float(np.linalg.norm(third[0] - meeting) - np.linalg.norm(third[-1] - meeting))


def either_hand_above_shoulder(p):
    return max(hand_above_shoulder(p, "left"), hand_above_shoulder(p, "right"))


def moves_forward(metres):
    return (f"moves forward > {metres:g} m", lambda a: (forward_travel(a[0]), forward_travel(a[0]) > metres))


def raises_hand(side):
    return (f"{side} hand above shoulder > 15% of frames",
            lambda a: (hand_above_shoulder(a[0], side), hand_above_shoulder(a[0], side) > 0.15))


def lifts_ankle(side):
    return (f"{side} ankle lifts > 25 cm", lambda a: (ankle_lift(a[0], side), ankle_lift(a[0], side) > 0.25))


def hand_higher(side):
    other = "left" if side == "right" else "right"
    return (f"{side} hand higher than {other}",
            lambda a: (hand_above_shoulder(a[0], side) - hand_above_shoulder(a[0], other),
                       hand_above_shoulder(a[0], side) > hand_above_shoulder(a[0], other)))


def ankle_higher(side):
    other = "left" if side == "right" else "right"
    return (f"{side} ankle lifts more than {other}",
            lambda a: (ankle_lift(a[0], side) - ankle_lift(a[0], other), ankle_lift(a[0], side) > ankle_lift(a[0], other)))


MOVES_BACKWARD = ("moves backward > 0.5 m", lambda a: (forward_travel(a[0]), forward_travel(a[0]) < -0.5))
RISES = ("pelvis rises > 10 cm", lambda a: (pelvis_rise(a[0]), pelvis_rise(a[0]) > 0.10))
SITS = ("pelvis drops below 60%", lambda a: (pelvis_drop_ratio(a[0]), pelvis_drop_ratio(a[0]) < 0.6))
APART = ("pelvises stay > 30 cm apart", lambda a: (min_pelvis_distance(a), min_pelvis_distance(a) > 0.3))
HANDS_MEET = ("right hands within 15 cm", lambda a: (right_hands_distance(a), right_hands_distance(a) < 0.15))
# Three-person scenes: a pair, and a newcomer who walks up to it and raises a hand.
FIRST_TWO_HANDS_MEET = ("first two: " + HANDS_MEET[0], HANDS_MEET[1])
THIRD_APPROACHES = ("third comes > 0.5 m closer to the first two",
                    lambda a: (approach_to_first_two(a), approach_to_first_two(a) > 0.5))
THIRD_RAISES_A_HAND = ("third: a hand above the shoulder > 15% of frames",
                       lambda a: (either_hand_above_shoulder(a[2]), either_hand_above_shoulder(a[2]) > 0.15))


# (prompt, agents, seconds, [(check name, function of agents -> (value, passed))])
CASES = [
    ("someone strolls forward", 1, 5, [moves_forward(1.0)]),
    ("a man jogs ahead quickly", 1, 5, [moves_forward(1.5)]),
    ("a person steps backwards", 1, 5, [MOVES_BACKWARD]),
    ("a woman leaps up in place", 1, 4, [RISES]),
    ("a person waves the right hand", 1, 4, [
        raises_hand("right"),
        hand_higher("right")]),
    ("a person waves with the left hand", 1, 4, [raises_hand("left")]),
    ("the person kicks with the left foot", 1, 4, [
        lifts_ankle("left"),
        ankle_higher("left")]),
    ("a person kicks with the right leg", 1, 4, [lifts_ankle("right")]),
    ("a man sits on the floor", 1, 6, [SITS]),
    ("two friends shake hands", 2, 5, [HANDS_MEET, APART]),
    ("two people walk next to each other", 2, 5, [
        APART,
        ("first person moves forward > 1 m", lambda a: (forward_travel(a[0]), forward_travel(a[0]) > 1.0))]),
    ("three people stand in a circle", 3, 5, [APART]),
    ("two people shake hands, then a third walks up and waves", 3, 6, [
        FIRST_TWO_HANDS_MEET,
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
]


# The same actions in words the checks above do not use (--set paraphrases).
PARAPHRASES = [
    ("an individual strides ahead", 1, 5, [moves_forward(1.0)]),
    ("a man runs forward", 1, 5, [moves_forward(1.5)]),
    ("a lady hops up and down", 1, 4, [RISES]),
    ("a child jumps high", 1, 4, [RISES]),
    ("a guy raises his left arm and waves", 1, 4, [raises_hand("left")]),
    ("someone waves hello with the right hand", 1, 4, [raises_hand("right")]),
    ("a person kicks forward with the right foot", 1, 4, [lifts_ankle("right")]),
    ("a woman kicks her left leg", 1, 4, [lifts_ankle("left")]),
    ("a person sits down on the ground", 1, 6, [SITS]),
    ("the man takes a seat on the floor", 1, 6, [SITS]),
    ("two men greet each other with a handshake", 2, 5, [HANDS_MEET, APART]),
    ("two people walk side by side", 2, 5, [APART, moves_forward(1.0)]),
    ("two people hug", 2, 5, []),
    ("four people stand around talking", 4, 5, [APART]),
    ("five people walk together", 5, 6, [APART]),
    ("a person walks forward while another jumps", 2, 5, [APART]),
]

# Prompts written by someone who had not seen the corpus's captions, as a user would type them
# (--set heldout).
HELDOUT = [
    # walking / running forward
    ("a soldier marches forward in a straight line", 1, 5, [moves_forward(1.0)]),
    ("an old man slowly shuffles forward, slightly hunched over", 1, 6, [moves_forward(0.5)]),
    ("sprinter bursts off the line and runs straight ahead at full speed", 1, 5, [moves_forward(1.5)]),
    ("Walk forward confidently, arms swinging naturally.", 1, 5, [moves_forward(1.0)]),
    # walking backwards
    ("a person carefully walks backwards, one step at a time", 1, 5, [
        MOVES_BACKWARD]),
    ("someone nervously backs away a few steps", 1, 4, [
        MOVES_BACKWARD]),
    # jumping
    ("a kid jumps up and down excitedly", 1, 4, [RISES]),
    ("a woman jumps forward with both feet together", 1, 4, [RISES, moves_forward(0.3)]),
    # raising / waving a named hand
    ("a woman raises her right hand above her head", 1, 4, [raises_hand("right")]),
    ("standing still, a man waves goodbye with his left hand", 1, 4, [raises_hand("left")]),
    ("a girl lifts her left arm high and waves at a friend across the street", 1, 4, [
        raises_hand("left"),
        hand_higher("left")]),
    ("the referee puts his right arm straight up in the air", 1, 4, [raises_hand("right")]),
    # kicking with a named foot
    ("a footballer kicks the ball hard with his right foot", 1, 4, [lifts_ankle("right")]),
    ("martial artist throws a high front kick with the left leg", 1, 4, [
        lifts_ankle("left"),
        ankle_higher("left")]),
    # sitting down on the floor
    ("a tired hiker plops down on the ground to rest", 1, 6, [SITS]),
    ("a person lowers themselves to the floor and sits cross-legged", 1, 6, [SITS]),
    # two people shaking hands
    ("two business partners shake hands firmly to close the deal", 2, 5, [HANDS_MEET, APART]),
    # walking together / groups of 2-6
    ("a couple walks down the street together, side by side", 2, 6, [APART, moves_forward(1.0)]),
    ("three soldiers march forward in a row", 3, 6, [APART, moves_forward(1.0)]),
    ("a group of four friends hangs out, standing around and chatting", 4, 5, [APART]),
    ("six people wait in a loose crowd", 6, 5, [APART]),
    ("two boxers circle each other, sparring", 2, 5, [APART]),
    # a third person walks up to two others
    ("two coworkers are chatting when a third one walks over and waves at them", 3, 6, [
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("after two men shake hands, a woman comes over to join them", 3, 6, [
        FIRST_TWO_HANDS_MEET,
        THIRD_APPROACHES,
        APART]),
]

# A second such set, written later by another hand and kept for the final word on a candidate
# (--set heldout2).
HELDOUT2 = [
    # walking / running forward
    ("walk cycle, forward, relaxed pace", 1, 5, [moves_forward(1.0)]),
    ("A tourist ambles down the pier, glancing at the boats as she goes.", 1, 6, [moves_forward(0.5)]),
    ("guard NPC dashes down the corridor toward the alarm, top speed", 1, 5, [moves_forward(1.5)]),
    # walking backwards
    ("backpedal a few steps", 1, 4, [
        MOVES_BACKWARD]),
    ("the goalkeeper retreats toward his line in reverse, keeping his eyes on the play in front of him", 1, 5, [
        MOVES_BACKWARD]),
    # jumping
    ("jump!", 1, 4, [RISES]),
    ("a basketball player springs upward to grab the rebound", 1, 4, [RISES]),
    ("victory celebration: the athlete bounces on the spot, thrilled after crossing the finish", 1, 4, [RISES]),
    # raising / waving a named hand
    ("a student puts up her right hand to ask the teacher a question", 1, 4, [
        raises_hand("right"),
        hand_higher("right")]),
    ("left-hand wave toward the camera, idle stance", 1, 4, [raises_hand("left")]),
    ("a cheerful tour guide holds his left arm up overhead so his group can spot him in the crowd", 1, 5, [
        raises_hand("left"),
        hand_higher("left")]),
    ("standing at the curb, a man hails a cab with his right arm stretched high", 1, 4, [raises_hand("right")]),
    # kicking with a named foot
    ("the punter boots the ball downfield, right-footed", 1, 4, [lifts_ankle("right")]),
    ("frustrated, a guy lashes out and boots a trash can with his left foot", 1, 4, [
        lifts_ankle("left"),
        ankle_higher("left")]),
    ("can-can dancer flings her left leg up high", 1, 4, [lifts_ankle("left")]),
    # sitting down on the floor
    ("a kid drops down to sit on the carpet for story time", 1, 6, [SITS]),
    ("Character crouches and settles onto the grass in a seated pose, then stays there, relaxed.", 1, 6, [SITS]),
    # two people shaking hands
    ("two diplomats clasp right hands in front of the press", 2, 5, [HANDS_MEET, APART]),
    ("pre-match: the two team captains shake hands at midfield", 2, 5, [HANDS_MEET, APART]),
    # walking together / groups of 2-6
    ("a pair of hikers trek along a trail together, one just beside the other", 2, 6, [APART, moves_forward(1.0)]),
    ("5 npcs idling as a group on a street corner", 5, 5, [APART]),
    ("six students cross the campus lawn as a group on their way to lecture", 6, 6, [APART, moves_forward(1.0)]),
    # a third person walks up to two others
    ("two neighbours are talking over the fence; a mail carrier approaches them and lifts a hand in greeting", 3, 6, [
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("two traders shake on the bet, and afterwards a friend makes his way over to them", 3, 6, [
        FIRST_TWO_HANDS_MEET,
        THIRD_APPROACHES,
        APART]),
]
# Short commands and fragments, as typed in a hurry, written by someone who had not seen the corpus's captions (--set heldout3).
HELDOUT3 = [
    # walking / running forward
    ("walk forward a few steps", 1, 5, [moves_forward(1.0)]),
    ("SPRINT straight ahead", 1, 5, [moves_forward(1.5)]),
    ("jogs forward, steady pace", 1, 5, [moves_forward(1.5)]),
    # walking backwards
    ("backwards walk, slow", 1, 5, [
        MOVES_BACKWARD]),
    ("Back up!", 1, 4, [
        MOVES_BACKWARD]),
    # jumping
    ("hop in place", 1, 4, [RISES]),
    ("big jump up, both feet", 1, 4, [RISES]),
    ("jumps up, lands, jumps again", 1, 5, [RISES]),
    # sitting down on the floor
    ("sit on the ground", 1, 6, [SITS]),
    ("sitting down, floor", 1, 6, [SITS]),
    ("Stand, then sit down on the ground.", 1, 6, [SITS]),
    # waving a named hand
    ("Wave, right hand!", 1, 4, [
        raises_hand("right"),
        hand_higher("right")]),
    ("waves with left hand", 1, 4, [raises_hand("left")]),
    ("raise left arm + wave", 1, 4, [
        raises_hand("left"),
        hand_higher("left")]),
    ("walk forward, then wave right hand", 1, 6, [moves_forward(1.0), raises_hand("right")]),
    # kicking with a named foot
    ("right foot kick", 1, 4, [
        lifts_ankle("right"),
        ankle_higher("right")]),
    ("front kick - left foot", 1, 4, [
        lifts_ankle("left"),
        ankle_higher("left")]),
    ("kicks with right leg, then walks back", 1, 5, [lifts_ankle("right"), MOVES_BACKWARD]),
    # two people shaking hands
    ("handshake, 2 people", 2, 5, [HANDS_MEET, APART]),
    ("two guys shaking hands!", 2, 5, [HANDS_MEET, APART]),
    # walking together / a small group
    ("pair walking fwd, shoulder to shoulder", 2, 6, [APART, moves_forward(1.0)]),
    ("small group of 3, standing idle", 3, 5, [APART]),
    # a third person walks up to two others
    ("2 people chatting; 3rd walks up + waves", 3, 6, [
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("npc A + B shake hands, C walks over and waves", 3, 6, [
        FIRST_TWO_HANDS_MEET,
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
]
# A fourth such set, written without seeing the corpus's captions, weighted toward scenes with several people:
# handshakes, pairs walking, a newcomer who comes up to two others and waves, and groups (--set heldout4).
HELDOUT4 = [
    # one person: walking / running forward, backing up
    ("Character walks forward at a brisk pace, eyes straight ahead.", 1, 5, [moves_forward(1.0)]),
    ("run forward fast like something is chasing you", 1, 5, [moves_forward(1.5)]),
    ("a cautious hiker takes several steps backward away from the cliff edge", 1, 5, [
        MOVES_BACKWARD]),
    # one person: jumping, sitting
    ("crouch, then jump straight up as high as possible", 1, 4, [RISES]),
    ("sits down on the floor and hugs his knees", 1, 6, [SITS]),
    # one person: raising / waving a named hand
    ("friendly greeting wave, right hand", 1, 4, [
        raises_hand("right"),
        hand_higher("right")]),
    ("A woman spots someone far away and waves to them with her left hand.", 1, 4, [
        raises_hand("left"),
        hand_higher("left")]),
    ("shopkeeper NPC walks up to the counter and raises his right hand to get attention", 1, 6, [
        moves_forward(1.0),
        raises_hand("right")]),
    # two people shaking hands
    ("Two old friends bump into each other on the street and shake hands warmly.", 2, 5, [HANDS_MEET, APART]),
    ("handshake between coach and player", 2, 5, [HANDS_MEET, APART]),
    ("two strangers introduce themselves with a handshake", 2, 5, [HANDS_MEET, APART]),
    ("formal greeting, 2 characters shake hands", 2, 5, [HANDS_MEET, APART]),
    ("after the final whistle the two rival strikers reluctantly shake hands", 2, 5, [HANDS_MEET, APART]),
    # two people walking together
    ("two friends walk down the hallway together, chatting", 2, 6, [APART, moves_forward(1.0)]),
    ("Mother and son walking forward side by side.", 2, 6, [APART, moves_forward(1.0)]),
    ("2 guards on patrol, walking forward next to each other", 2, 6, [APART, moves_forward(1.0)]),
    # two people do something, a third comes up and waves
    ("two kids are playing together when their dad walks up and waves", 3, 6, [
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("the two players shake hands; then the referee jogs over and raises a hand", 3, 6, [
        FIRST_TWO_HANDS_MEET,
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("While two people stand talking, a latecomer hurries toward them, waving hello.", 3, 6, [
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("2 npcs shaking hands, 3rd npc approaches from behind and waves", 3, 6, [
        FIRST_TWO_HANDS_MEET,
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    ("Two colleagues chat by the coffee machine. Their manager strolls over and gives them a wave.", 3, 6, [
        THIRD_APPROACHES,
        THIRD_RAISES_A_HAND,
        APART]),
    # groups of 4-8 standing or walking
    ("a crowd of seven people standing around waiting for the bus", 7, 5, [APART]),
    ("group of 4 walking forward together", 4, 6, [APART, moves_forward(1.0)]),
    ("Eight tourists stand in a loose cluster listening to their guide.", 8, 5, [APART]),
]
SETS = {"checks": CASES, "paraphrases": PARAPHRASES, "heldout": HELDOUT, "heldout2": HELDOUT2, "heldout3": HELDOUT3, "heldout4": HELDOUT4}
GROUND = ("feet on the ground (median lowest foot joint in [-3, 10] cm)",
          lambda a: (min(ground_offset(x) for x in a), all(-0.03 <= ground_offset(x) <= 0.10 for x in a)))


def run(args):
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for prompt, agents, seconds, checks in SETS[args.set]:
            outcomes = {name: [] for name, _ in checks + [GROUND]}
            for seed in range(args.seeds):
                out = pathlib.Path(tmp) / "scene.json"
                cmd = [args.umf, "generate", "--prompt", prompt, "--agents", str(agents), "--seconds", str(seconds),
                       "--seed", str(seed), "--out", str(out), "--model", args.model, "--quiet"]
                if args.no_keep_apart:
                    cmd.append("--no-keep-apart")
                if args.no_solve:
                    cmd.append("--no-solve")
                cmd += ["--precision", args.precision] + shlex.split(args.generate_args)
                done = subprocess.run(cmd, capture_output=True, text=True)
                if done.returncode != 0:
                    sys.exit(f"umf generate failed for '{prompt}': {done.stderr}")
                scene = json.loads(out.read_text())
                positions = [np.array(a["positions"], dtype=np.float64) for a in scene["agents"]]
                for name, check in checks + [GROUND]:
                    value, passed = check(positions)
                    outcomes[name].append((value, bool(passed)))
            for name, values in outcomes.items():
                rate = sum(p for _, p in values) / len(values)
                median = float(np.median([v for v, _ in values]))
                results.append({"prompt": prompt, "agents": agents, "check": name, "pass_rate": rate,
                                "median_value": median})
                print(f"{rate * 100:5.0f}%  median {median:7.3f}  {prompt!r} ({agents}): {name}")
    passed = sum(r["pass_rate"] >= 0.5 for r in results)
    print(f"{passed} of {len(results)} checks pass on at least half of the seeds")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--umf", default=str(ROOT / "build" / "bin" / "umf"))
    parser.add_argument("--model", default=str(ROOT / "samples" / "models" / "umf-default.umf"))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--set", choices=sorted(SETS), default="checks",
                        help="the checks above, the same actions in other words, or prompts written without seeing the captions")
    parser.add_argument("--json")
    parser.add_argument("--no-keep-apart", action="store_true",
                        help="check the model's own placement (no separation of overlapping people)")
    parser.add_argument("--no-solve", action="store_true",
                        help="check the decoder's own joints (no bone-length-true solve, feet not planted)")
    parser.add_argument("--precision", choices=["fp32", "bf16"], default="fp32",
                        help="the generator's matrix products (umf generate --precision)")
    parser.add_argument("--generate-args", default="",
                        help="more options for umf generate, e.g. \"--guidance 2 --sflow-steps 20\"")
    run(parser.parse_args())


if __name__ == "__main__":
    main()
