"""Darwin's social behaviours: events -> emotion groups -> gesture keyframes and speech, with variety."""
import json

import numpy as np
import pytest

from robot.behaviour import (BEHAVIOURS_PATH, EMOTIONS, EVENTS, BehaviourError, Behaviours, event_for_shot,
                             load_behaviours)
from robot.gesture import SPEED_FRACTION
from robot.ik import gaze_error_deg
from robot.model import HEAD_JOINTS, SITTING_POSE, DarwinModel


@pytest.fixture(scope="module")
def model():
    return DarwinModel()


@pytest.fixture(scope="module")
def repertoire(model):
    return Behaviours(seed=3, model=model)


def _all_motions(repertoire):
    for emotion in EMOTIONS:
        for name in repertoire.data.emotions[emotion].gestures:
            yield emotion, name, repertoire.motion(emotion, name)


def test_every_keyframe_of_every_gesture_is_within_the_limits(repertoire, model):
    count = 0
    for emotion, name, motion in _all_motions(repertoire):
        for pose in motion.poses:
            assert model.limit_violations(pose) == [], (emotion, name)
        for t in np.linspace(0, motion.duration, 200):
            assert model.limit_violations(motion.sample(t)) == [], (emotion, name, t)
        count += 1
    assert count >= 2 * len(EMOTIONS)


def test_gestures_respect_the_servo_speed_and_return_to_sitting(repertoire, model):
    dt = 0.002
    for emotion, name, motion in _all_motions(repertoire):
        ts = np.arange(0, motion.duration + dt, dt)
        names = list(SITTING_POSE)
        q = np.array([[j[n] for n in names] for j in map(motion.sample, ts)])
        v = np.abs(np.diff(q, axis=0)) / dt
        assert np.all(v <= SPEED_FRACTION * np.array([model.velocity[n] for n in names]) + 1e-6), (emotion, name)
        end = motion.sample(motion.duration)
        assert {n: end[n] for n in names if n not in HEAD_JOINTS} == pytest.approx(
            {n: SITTING_POSE[n] for n in names if n not in HEAD_JOINTS})
        assert v.max() > 0.2, (emotion, name)  # it visibly moves


def test_every_behaviour_ends_looking_straight_at_its_last_gaze_target(repertoire, model):
    scene = repertoire.scene
    targets = {"teacher": scene.teacher_face, "tablet": scene.tablet.uv_to_world(0.5, 0.5)}
    for emotion, name, motion in _all_motions(repertoire):
        keys = repertoire.data.emotions[emotion].gestures[name]
        look = next((k.look for k in reversed(keys) if k.look), "tablet")
        end = motion.sample(motion.duration)
        assert model.limit_violations(end) == [], (emotion, name)
        error = gaze_error_deg(end["head_pan"], end["head_tilt"], scene.world_to_torso(targets[look]), model)
        assert error < 0.5, (emotion, name, look, error)  # no nod, shake or slump left in the head


def test_gestures_start_from_the_current_pose(repertoire):
    current = dict(SITTING_POSE, head_pan=0.3, r_el=0.9)
    motion = repertoire.motion("happy", "fist_pump", current)
    assert motion.sample(0.0) == pytest.approx(current)


def test_eye_contact_looks_at_the_teacher(repertoire, model):
    motion = repertoire.motion("attentive", "eye_contact_nod")
    j = motion.sample(float(motion.times[1]))  # the first keyframe: look at the teacher
    face = repertoire.scene.world_to_torso(repertoire.scene.teacher_face)
    assert gaze_error_deg(j["head_pan"], j["head_tilt"], face, model) < 2.0


def test_every_event_gets_an_emotion_line_and_gesture(model):
    b = Behaviours(seed=1, model=model)
    for event in EVENTS:
        r = b.react(event)
        assert r.emotion in b.data.events[event].emotions
        assert r.speech and r.gesture in b.data.emotions[r.emotion].gestures
    assert b.react("robot_failed").emotion == "sad"
    assert b.react("robot_succeeded").emotion == "happy"


def test_variety_without_back_to_back_repeats(model):
    b = Behaviours(seed=5, model=model)
    lines = [b.react("robot_succeeded").speech for _ in range(20)]
    assert len(set(lines)) >= 4
    assert all(a != c for a, c in zip(lines, lines[1:]))
    gestures = [b.react("robot_failed").gesture for _ in range(6)]
    assert all(a != c for a, c in zip(gestures, gestures[1:]))


def test_seeded_choices_repeat(model):
    a, b = Behaviours(seed=8, model=model), Behaviours(seed=8, model=model)
    assert [a.react(e).speech for e in EVENTS * 3] == [b.react(e).speech for e in EVENTS * 3]


def test_event_for_shot():
    assert event_for_shot("teacher", won=False, lost=True, pigs_killed=0, score_gained=0) == "teacher_demonstrated"
    assert event_for_shot("robot", won=False, lost=False, pigs_killed=1, score_gained=5000) == "robot_succeeded"
    assert event_for_shot("robot", won=False, lost=False, pigs_killed=0, score_gained=0) == "robot_failed"
    # points without a pig are not a success, lost level or not ("Yes! I did it!" with the pig alive)
    assert event_for_shot("robot", won=False, lost=True, pigs_killed=0, score_gained=300) == "robot_hit"
    assert event_for_shot("robot", won=False, lost=False, pigs_killed=0, score_gained=430) == "robot_hit"
    assert event_for_shot("robot", won=True, lost=False, pigs_killed=0, score_gained=430) == "robot_succeeded"
    with pytest.raises(ValueError, match="who"):
        event_for_shot("cat", won=False, lost=False, pigs_killed=0, score_gained=0)


def test_unknown_event_is_refused(repertoire):
    with pytest.raises(ValueError, match="unknown behaviour event 'dance'"):
        repertoire.react("dance")


def _write(tmp_path, doc):
    p = tmp_path / "behaviours.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    return p


def test_bad_behaviour_files_name_the_place(tmp_path):
    good = json.loads(BEHAVIOURS_PATH.read_text())
    with pytest.raises(BehaviourError, match=r"behaviours.json:2:"):
        load_behaviours(_write(tmp_path, '{\n "events": nope}'))
    bad = json.loads(json.dumps(good))
    bad["emotions"]["happy"]["gestures"]["cheer"][1]["both"] = [1.0, "up"]
    with pytest.raises(BehaviourError, match=r"emotions.happy.gestures.cheer\[1\].both must be a list of 3"):
        load_behaviours(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["events"]["robot_failed"]["emotions"] = {"grumpy": 1}
    with pytest.raises(BehaviourError, match=r"events.robot_failed.emotions: unknown emotion 'grumpy'"):
        load_behaviours(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["emotions"]["sad"]["gestures"]["slump"][1]["t"] = 0.5
    with pytest.raises(BehaviourError, match=r"slump: keyframe times must increase"):
        load_behaviours(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["emotions"]["waiting"]["gestures"]["sway"][0]["wiggle"] = 1
    with pytest.raises(BehaviourError, match=r"unknown field\(s\) wiggle"):
        load_behaviours(_write(tmp_path, bad))


def test_no_gesture_puts_a_hand_through_the_tablet(repertoire, model):
    scene = repertoire.scene
    for emotion, name, motion in _all_motions(repertoire):
        for t in np.linspace(0, motion.duration, 80):
            j = motion.sample(t)
            for frame in ("r_hand_tip", "l_hand_tip", "r_lower_arm", "l_lower_arm"):
                u, v, h = scene.tablet.world_to_uv(scene.torso_to_world(model.frame_pose(frame, j)[1]))
                if -0.1 <= u <= 1.1 and -0.1 <= v <= 1.1:
                    assert h > 0.01, (emotion, name, t, frame)


def test_speech_and_gesture_asked_separately_belong_to_one_reaction():
    from robot import behaviour

    for _ in range(6):
        line = behaviour.speech_for("teacher_idle")
        motion = behaviour.gesture_for("teacher_idle")
        group = next(e for e in EMOTIONS if line in behaviour._default().data.emotions[e].speech)
        assert motion.name in behaviour._default().data.emotions[group].gestures
    r = behaviour.react("robot_succeeded")
    assert behaviour.gesture_for("robot_succeeded").name == r.gesture
    current = dict(SITTING_POSE, head_pan=0.4)
    behaviour.speech_for("interrupted")
    assert behaviour.gesture_for("interrupted", current).sample(0.0)["head_pan"] == pytest.approx(0.4)


def test_a_keyframe_outside_the_limits_is_refused_by_name(tmp_path, model):
    doc = json.loads(BEHAVIOURS_PATH.read_text())
    doc["emotions"]["sad"]["gestures"]["slump"][0]["both"] = [0.05, -1.2, -1.3]  # the roll limit is -0.68
    with pytest.raises(BehaviourError, match=r"emotions.sad.gestures.slump\[0\]: outside the joint limits: r_sho_roll"):
        Behaviours(seed=0, path=_write(tmp_path, doc), model=model)
